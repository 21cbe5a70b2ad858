"""Joint models behind the firmware emulator: what the servos do with a commanded target.

The emulator drives any :class:`JointModel`.  The default, :class:`FirstOrderJoints`, moves each
joint toward its target like a first-order servo with a speed limit.  A MuJoCo twin can back the
emulator instead (so the twin mirrors the bench) by implementing the same three methods.  All
values are in the interface's units: ``(j1_mm, j2_mm, j3_rad, j4_rad)``, time in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Protocol, runtime_checkable

__all__ = ["FirstOrderJoints", "JointModel", "StuckJoints"]

Joints = tuple[float, float, float, float]


@runtime_checkable
class JointModel(Protocol):
    """The hook between the emulated firmware and whatever moves the joints."""

    def command(self, joints: Joints) -> None:
        """New servo setpoints (mm, mm, rad, rad); to stop, command the current joints."""
        ...

    def joints(self) -> Joints:
        """Measured joint values now (mm, mm, rad, rad)."""
        ...

    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` seconds of motion happen (a model that runs on its own may ignore it)."""
        ...


class FirstOrderJoints:
    """Each joint approaches its setpoint exponentially with time constant ``time_constant_s``,
    at most at ``max_speed`` (mm/s, mm/s, rad/s, rad/s), and snaps onto it within ``snap``
    (mm, mm, rad, rad; half a protocol count by default)."""

    def __init__(
        self,
        initial: Joints = (0.0, 0.0, 0.0, 0.0),
        *,
        time_constant_s: float = 0.03,
        max_speed: Joints = (200.0, 200.0, 2.0, 2.0),
        snap: Joints = (0.5e-3, 0.5e-3, 0.5e-6, 0.5e-6),
    ) -> None:
        if time_constant_s <= 0.0:
            raise ValueError(f"time_constant_s must be positive, got {time_constant_s}")
        if any(v <= 0.0 for v in max_speed):
            raise ValueError(f"max_speed must be positive, got {max_speed}")
        self._q = [float(v) for v in initial]
        self._target = list(self._q)
        self.time_constant_s = time_constant_s
        self.max_speed = tuple(max_speed)
        self.snap = tuple(snap)

    def command(self, joints: Joints) -> None:
        self._target = [float(v) for v in joints]

    def joints(self) -> Joints:
        q = self._q
        return (q[0], q[1], q[2], q[3])

    def advance(self, dt_s: float) -> None:
        if dt_s <= 0.0:
            return
        decay = 1.0 - math.exp(-dt_s / self.time_constant_s)
        for i, (q, target) in enumerate(zip(self._q, self._target, strict=True)):
            limit = self.max_speed[i] * dt_s
            step = max(-limit, min(limit, (target - q) * decay))
            q += step
            self._q[i] = target if abs(target - q) <= self.snap[i] else q


class StuckJoints:
    """Wraps a model so that the joints at ``indices`` (0..3) never leave where they are."""

    def __init__(self, inner: JointModel, indices: Iterable[int]) -> None:
        self.inner = inner
        self.indices = frozenset(indices)
        if not self.indices <= {0, 1, 2, 3}:
            raise ValueError(f"stuck joint indices must be 0..3, got {sorted(self.indices)}")
        self._frozen = inner.joints()

    def command(self, joints: Joints) -> None:
        held = [self._frozen[i] if i in self.indices else v for i, v in enumerate(joints)]
        self.inner.command((held[0], held[1], held[2], held[3]))

    def joints(self) -> Joints:
        return self.inner.joints()

    def advance(self, dt_s: float) -> None:
        self.inner.advance(dt_s)
