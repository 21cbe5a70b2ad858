"""Fault injection for the firmware emulator, parsed from a SPEC string.

``corrupt=0.01,drop=0.05,delay_ms=5,disconnect_after=100,stuck=j2,seed=7``: keys are separated
by commas, each ``key=value``; an unknown key, a malformed value or one out of range raises
:class:`FaultSpecError` naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from models.robot import JOINT_NAMES

__all__ = ["FaultSpec", "FaultSpecError"]


class FaultSpecError(ValueError):
    """A fault SPEC string that cannot be understood; the message names the key."""


@dataclass(frozen=True)
class FaultSpec:
    """What the emulated wire and servos do wrong.

    Attributes
    ----------
    corrupt : probability that a byte is corrupted (XOR with a random non-zero byte), per byte,
        in both directions.
    drop : probability that a whole frame is lost, per frame, in both directions.
    delay_ms : extra delay (ms) before every reply leaves the firmware.
    disconnect_after : after this many frames received the port goes away (the cable is
        pulled); ``None`` never.
    stuck : indices (0..3) of joints that do not move whatever is commanded; in SPEC as joint
        names (``j2`` or ``j2_across``) joined by ``+``.
    seed : seed of the fault random generator; ``None`` draws one.
    """

    corrupt: float = 0.0
    drop: float = 0.0
    delay_ms: float = 0.0
    disconnect_after: int | None = None
    stuck: frozenset[int] = frozenset()
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("corrupt", "drop"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise FaultSpecError(f"fault {name}={value}: a probability must be in [0, 1]")
        if not 0.0 <= self.delay_ms <= 10_000.0:
            raise FaultSpecError(f"fault delay_ms={self.delay_ms}: must be in [0, 10000]")
        if self.disconnect_after is not None and self.disconnect_after < 1:
            raise FaultSpecError(f"fault disconnect_after={self.disconnect_after}: must be >= 1")
        if not set(self.stuck) <= {0, 1, 2, 3}:
            raise FaultSpecError(f"fault stuck={sorted(self.stuck)}: joint indices are 0..3")

    @classmethod
    def parse(cls, spec: str) -> FaultSpec:
        """Parse ``spec`` (empty: no faults)."""
        known = [f.name for f in fields(cls)]
        values: dict[str, object] = {}
        for item in filter(None, (part.strip() for part in spec.split(","))):
            key, sep, text = item.partition("=")
            key, text = key.strip(), text.strip()
            if not sep or not text:
                raise FaultSpecError(f"fault {item!r}: expected key=value")
            if key not in known:
                raise FaultSpecError(f"unknown fault key {key!r}; known keys: {', '.join(known)}")
            if key in values:
                raise FaultSpecError(f"fault key {key!r} given twice")
            values[key] = _parse_value(key, text)
        return cls(**values)  # type: ignore[arg-type]


def _parse_value(key: str, text: str) -> object:
    try:
        if key in ("corrupt", "drop", "delay_ms"):
            return float(text)
        if key in ("disconnect_after", "seed"):
            return int(text)
    except ValueError:
        raise FaultSpecError(f"fault {key}={text!r}: not a number") from None
    return frozenset(_joint_index(name) for name in text.split("+"))


def _joint_index(name: str) -> int:
    name = name.strip()
    for i, full in enumerate(JOINT_NAMES):
        if name in (full, full.split("_")[0]):
            return i
    raise FaultSpecError(
        f"fault stuck={name!r}: not a joint; joints: {', '.join(JOINT_NAMES)} (or j1..j4)"
    )
