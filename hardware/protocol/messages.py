"""The messages of the robot's serial protocol as frozen records, and their payload codec.

Joint values travel as integer counts (µm for j1, j2; µrad for j3, j4; see
``hardware.protocol.codes``).  ``encode_message`` gives wire bytes; ``decode_message`` turns a
decoded :class:`~hardware.protocol.frame.Frame` back into a record.  Byte layouts are in
``docs/serial-protocol.md``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar

from hardware.protocol.codes import NO_JOINT, PROTOCOL_VERSION, Fault, MsgType, NakReason
from hardware.protocol.frame import Frame, encode_frame

__all__ = [
    "COMMANDS",
    "Ack",
    "Command",
    "FaultReport",
    "GetState",
    "Heartbeat",
    "Hello",
    "Home",
    "Laser",
    "Message",
    "MessageError",
    "Move",
    "Nak",
    "Reply",
    "State",
    "Stop",
    "Version",
    "decode_message",
    "encode_message",
]

Counts = tuple[int, int, int, int]


class MessageError(ValueError):
    """A frame with a valid CRC whose type or payload this protocol version does not know.

    ``reason`` is the :class:`NakReason` the firmware answers it with.
    """

    def __init__(self, message: str, reason: NakReason) -> None:
        super().__init__(message)
        self.reason = reason


def _joint_index(joint: int) -> int:
    if not (0 <= joint <= 3 or joint == NO_JOINT):
        raise ValueError(f"joint index {joint} is neither 0..3 nor NO_JOINT (0xFF)")
    return joint


@dataclass(frozen=True)
class Hello:
    """Open a session; answered with :class:`Version` (or NAK ``VERSION``)."""

    TYPE: ClassVar[MsgType] = MsgType.HELLO
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    protocol_version: int = PROTOCOL_VERSION

    def fields(self) -> tuple:
        return (self.protocol_version,)


@dataclass(frozen=True)
class Home:
    """Clear latched faults (unless the e-stop is pressed) and drive to the reference position."""

    TYPE: ClassVar[MsgType] = MsgType.HOME
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<")

    def fields(self) -> tuple:
        return ()


@dataclass(frozen=True)
class Move:
    """New joint targets, counts (µm, µm, µrad, µrad) in ``JOINT_NAMES`` order."""

    TYPE: ClassVar[MsgType] = MsgType.MOVE
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<4i")
    target: Counts

    def fields(self) -> tuple:
        return tuple(self.target)


@dataclass(frozen=True)
class GetState:
    """Ask for a :class:`State` report."""

    TYPE: ClassVar[MsgType] = MsgType.GET_STATE
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<")

    def fields(self) -> tuple:
        return ()


@dataclass(frozen=True)
class Laser:
    """Switch the aiming laser on or off."""

    TYPE: ClassVar[MsgType] = MsgType.LASER
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    on: bool

    def fields(self) -> tuple:
        return (int(self.on),)


@dataclass(frozen=True)
class Stop:
    """Stop motion where the joints are now and turn the laser off."""

    TYPE: ClassVar[MsgType] = MsgType.STOP
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<")

    def fields(self) -> tuple:
        return ()


@dataclass(frozen=True)
class Heartbeat:
    """Keep the watchdog fed; never answered."""

    TYPE: ClassVar[MsgType] = MsgType.HEARTBEAT
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<")

    def fields(self) -> tuple:
        return ()


@dataclass(frozen=True)
class Ack:
    """The command of the same seq was accepted (and executed, or started for HOME)."""

    TYPE: ClassVar[MsgType] = MsgType.ACK
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    command: MsgType

    def fields(self) -> tuple:
        return (int(self.command),)


@dataclass(frozen=True)
class Nak:
    """The command of the same seq was refused for ``reason``; ``joint`` 0..3 or ``NO_JOINT``."""

    TYPE: ClassVar[MsgType] = MsgType.NAK
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<BBB")
    command: int
    reason: NakReason
    joint: int = NO_JOINT

    def fields(self) -> tuple:
        return (self.command, int(self.reason), _joint_index(self.joint))


@dataclass(frozen=True)
class Version:
    """Answer to :class:`Hello`: protocol and firmware versions and the watchdog period (ms)."""

    TYPE: ClassVar[MsgType] = MsgType.VERSION
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<BBBBH")
    protocol_version: int
    firmware: tuple[int, int, int]
    watchdog_ms: int

    def fields(self) -> tuple:
        return (self.protocol_version, *self.firmware, self.watchdog_ms)


@dataclass(frozen=True)
class State:
    """Answer to :class:`GetState`.

    ``joints`` measured and ``target`` commanded counts (µm, µm, µrad, µrad); ``target`` is
    ``None`` before the first HOME or MOVE.  ``fault`` is the latched fault and ``fault_joint``
    the joint it concerns (or ``NO_JOINT``); ``uptime_ms`` the firmware clock (wraps at 2**32).
    """

    TYPE: ClassVar[MsgType] = MsgType.STATE
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<4i4iBBBI")
    FLAG_TARGET: ClassVar[int] = 0x01
    FLAG_MOVING: ClassVar[int] = 0x02
    FLAG_LASER: ClassVar[int] = 0x04
    FLAG_HOMED: ClassVar[int] = 0x08
    FLAG_ESTOP: ClassVar[int] = 0x10
    joints: Counts
    target: Counts | None
    moving: bool
    laser_on: bool
    homed: bool
    estop_pressed: bool
    fault: Fault
    fault_joint: int
    uptime_ms: int

    def fields(self) -> tuple:
        flags = (
            (self.FLAG_TARGET if self.target is not None else 0)
            | (self.FLAG_MOVING if self.moving else 0)
            | (self.FLAG_LASER if self.laser_on else 0)
            | (self.FLAG_HOMED if self.homed else 0)
            | (self.FLAG_ESTOP if self.estop_pressed else 0)
        )
        target = self.target if self.target is not None else (0, 0, 0, 0)
        return (
            *self.joints,
            *target,
            flags,
            int(self.fault),
            _joint_index(self.fault_joint),
            self.uptime_ms,
        )


@dataclass(frozen=True)
class FaultReport:
    """Unsolicited: a fault has just latched.  Its seq is the firmware's own event counter."""

    TYPE: ClassVar[MsgType] = MsgType.FAULT
    FORMAT: ClassVar[struct.Struct] = struct.Struct("<BBI")
    fault: Fault
    joint: int
    uptime_ms: int

    def fields(self) -> tuple:
        return (int(self.fault), _joint_index(self.joint), self.uptime_ms)


Command = Hello | Home | Move | GetState | Laser | Stop | Heartbeat
Reply = Ack | Nak | Version | State | FaultReport
Message = Command | Reply

COMMANDS: tuple[type, ...] = (Hello, Home, Move, GetState, Laser, Stop, Heartbeat)
_BY_TYPE: dict[int, type] = {
    cls.TYPE: cls for cls in (*COMMANDS, Ack, Nak, Version, State, FaultReport)
}


def encode_message(message: Message, seq: int) -> bytes:
    """Wire bytes (COBS frame with delimiter) of ``message`` with sequence number ``seq``.

    Raises ``ValueError`` (``struct.error`` included) for a field that does not fit its layout.
    """
    try:
        payload = message.FORMAT.pack(*message.fields())
    except struct.error as err:
        raise ValueError(f"{type(message).__name__}: {err}") from None
    return encode_frame(Frame(type=int(message.TYPE), seq=seq, payload=payload))


def decode_message(frame: Frame) -> Message:
    """The record in ``frame``.  Raises :class:`MessageError` for an unknown type or a payload
    of the wrong length or with an out-of-range field."""
    cls = _BY_TYPE.get(frame.type)
    if cls is None:
        raise MessageError(f"unknown message type 0x{frame.type:02x}", NakReason.UNKNOWN_TYPE)
    if len(frame.payload) != cls.FORMAT.size:
        raise MessageError(
            f"{cls.__name__}: payload of {len(frame.payload)} bytes, expected {cls.FORMAT.size}",
            NakReason.BAD_PAYLOAD,
        )
    values = cls.FORMAT.unpack(frame.payload)
    try:
        return _build(cls, values)
    except ValueError as err:
        raise MessageError(f"{cls.__name__}: {err}", NakReason.BAD_PAYLOAD) from None


def _build(cls: type, v: tuple) -> Message:
    if cls is Move:
        return Move(target=(v[0], v[1], v[2], v[3]))
    if cls is Laser:
        if v[0] not in (0, 1):
            raise ValueError(f"laser byte {v[0]} is neither 0 nor 1")
        return Laser(on=bool(v[0]))
    if cls is Hello:
        return Hello(protocol_version=v[0])
    if cls is Ack:
        return Ack(command=MsgType(v[0]))
    if cls is Nak:
        return Nak(command=v[0], reason=NakReason(v[1]), joint=_joint_index(v[2]))
    if cls is Version:
        return Version(protocol_version=v[0], firmware=(v[1], v[2], v[3]), watchdog_ms=v[4])
    if cls is State:
        flags = v[8]
        return State(
            joints=(v[0], v[1], v[2], v[3]),
            target=(v[4], v[5], v[6], v[7]) if flags & State.FLAG_TARGET else None,
            moving=bool(flags & State.FLAG_MOVING),
            laser_on=bool(flags & State.FLAG_LASER),
            homed=bool(flags & State.FLAG_HOMED),
            estop_pressed=bool(flags & State.FLAG_ESTOP),
            fault=Fault(v[9]),
            fault_joint=_joint_index(v[10]),
            uptime_ms=v[11],
        )
    if cls is FaultReport:
        return FaultReport(fault=Fault(v[0]), joint=_joint_index(v[1]), uptime_ms=v[2])
    return cls()
