"""Numbers of the robot's serial protocol: message types, fault codes, refusal reasons, units.

Every value here is fixed by ``docs/serial-protocol.md``; change both together.
"""

from __future__ import annotations

import math
from enum import IntEnum

__all__ = [
    "NO_JOINT",
    "PROTOCOL_VERSION",
    "Fault",
    "MsgType",
    "NakReason",
    "counts_to_joints",
    "joints_to_counts",
]

PROTOCOL_VERSION = 1
NO_JOINT = 0xFF
"""Joint index byte meaning "no particular joint"."""

# j1, j2 travel in micrometres, j3, j4 in microradians.
_COUNTS_PER_UNIT = (1000.0, 1000.0, 1e6, 1e6)
_I32 = (-(2**31), 2**31 - 1)


class MsgType(IntEnum):
    """The ``type`` byte of a frame: 0x01..0x7F host to firmware, 0x81..0xFF firmware to host."""

    HELLO = 0x01
    HOME = 0x02
    MOVE = 0x03
    GET_STATE = 0x04
    LASER = 0x05
    STOP = 0x06
    HEARTBEAT = 0x07
    ACK = 0x81
    NAK = 0x82
    VERSION = 0x83
    STATE = 0x84
    FAULT = 0x85


class Fault(IntEnum):
    """A latched firmware fault; the lower-case name is ``RobotState.fault``."""

    NONE = 0
    LIMIT = 1
    WATCHDOG = 2
    ESTOP = 3
    STALL = 4

    @property
    def label(self) -> str | None:
        return None if self is Fault.NONE else self.name.lower()


class NakReason(IntEnum):
    """Why the firmware refused a command (second payload byte of a NAK)."""

    UNKNOWN_TYPE = 1
    BAD_PAYLOAD = 2
    LIMIT = 3
    NOT_HOMED = 4
    FAULT = 5
    ESTOP = 6
    VERSION = 7


def joints_to_counts(joints: tuple[float, float, float, float]) -> tuple[int, int, int, int]:
    """Joint values (mm, mm, rad, rad) to wire counts (µm, µm, µrad, µrad), rounded to nearest.

    Raises ``ValueError`` for a non-finite value or one beyond a signed 32-bit count.
    """
    if len(joints) != 4:
        raise ValueError(f"expected 4 joint values, got {len(joints)}")
    counts = []
    for i, (value, scale) in enumerate(zip(joints, _COUNTS_PER_UNIT, strict=True)):
        if not math.isfinite(value):
            raise ValueError(f"joint {i + 1}: {value} is not finite")
        count = round(float(value) * scale)
        if not _I32[0] <= count <= _I32[1]:
            raise ValueError(f"joint {i + 1}: {value} does not fit a 32-bit count")
        counts.append(count)
    return (counts[0], counts[1], counts[2], counts[3])


def counts_to_joints(counts: tuple[int, int, int, int]) -> tuple[float, float, float, float]:
    """Wire counts (µm, µm, µrad, µrad) to joint values (mm, mm, rad, rad)."""
    j = [c / s for c, s in zip(counts, _COUNTS_PER_UNIT, strict=True)]
    return (j[0], j[1], j[2], j[3])
