"""The robot firmware's behaviour, as the emulator plays it: pure logic, time passed in.

:class:`Firmware` takes decoded frames and the time, and answers with replies; :meth:`tick`
moves the joints and runs the watchdog and the stall and limit checks.  It keeps the log of
executed commands that tests compare with what the host commanded.  The rules are those of
``docs/serial-protocol.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

from hardware.emulator.joints import JointModel
from hardware.protocol import (
    NO_JOINT,
    PROTOCOL_VERSION,
    Ack,
    Command,
    Fault,
    FaultReport,
    Frame,
    GetState,
    Heartbeat,
    Hello,
    Home,
    Laser,
    MessageError,
    Move,
    Nak,
    NakReason,
    Reply,
    State,
    Stop,
    Version,
    counts_to_joints,
    decode_message,
    joints_to_counts,
)
from models.robot import JOINT_NAMES, LaserRobot

__all__ = ["ExecutedCommand", "Firmware", "FirmwareConfig", "FirmwareEvent"]

Counts = tuple[int, int, int, int]
Outgoing = tuple[int, Reply]
"""A reply and the seq it carries."""


REPLY_BIT = 0x80  # types 0x81..0xFF go firmware to host (hardware.protocol.codes.MsgType)


@dataclass(frozen=True)
class FirmwareConfig:
    """Tunables of the emulated firmware.

    ``watchdog_s``: silence (s) after which the laser goes off and motion stops;
    ``settle_counts``: a joint within this many counts of its target has settled;
    ``stall_timeout_s``: a moving joint whose error has not shrunk by ``stall_progress_counts``
    for this long has stalled; ``home_counts``: the reference position.
    """

    watchdog_s: float = 0.2
    settle_counts: Counts = (5, 5, 5, 5)
    stall_timeout_s: float = 0.3
    stall_progress_counts: int = 1
    home_counts: Counts = (0, 0, 0, 0)
    version: tuple[int, int, int] = (0, 1, 0)


@dataclass(frozen=True)
class ExecutedCommand:
    """A command the firmware executed (not a duplicate it only re-answered), with its reply."""

    time_s: float
    seq: int
    command: Command
    reply: Reply | None


@dataclass(frozen=True)
class FirmwareEvent:
    """Something the firmware did on its own: ``kind`` is ``fault`` or ``homed``."""

    time_s: float
    kind: str
    detail: str


_IDEMPOTENT = (GetState, Heartbeat)


class Firmware:
    """The firmware of one robot, driving ``joints`` within ``robot``'s limits."""

    def __init__(
        self,
        robot: LaserRobot,
        joints: JointModel,
        config: FirmwareConfig | None = None,
        *,
        now_s: float = 0.0,
    ) -> None:
        self.config = config or FirmwareConfig()
        self.joints = joints
        self.limits_counts = tuple(
            _limit_counts(robot.joint_limits()[name], i) for i, name in enumerate(JOINT_NAMES)
        )
        self.boot_s = now_s
        self._last_tick_s = now_s
        self.target: Counts | None = None
        self.laser_on = False
        self.homed = False
        self.homing = False
        self._returning: set[int] = set()  # joints HOME found beyond a limit, on their way back
        self.estop_pressed = False
        self.fault = Fault.NONE
        self.fault_joint = NO_JOINT
        self._last_rx_s: float | None = None  # None: watchdog not armed
        self._last_key: tuple[int, int, bytes] | None = None
        self._last_reply: Reply | None = None
        self._event_seq = 0
        self._best_error = [0, 0, 0, 0]
        self._progress_s = [now_s] * 4
        self.executed: list[ExecutedCommand] = []
        self.events: list[FirmwareEvent] = []
        self.duplicates = 0
        self.heartbeats = 0

    # ---- host traffic -------------------------------------------------------------------
    def receive(self, frame: Frame, now_s: float) -> list[Outgoing]:
        """Handle one CRC-valid frame from the host; the replies to send, with their seqs."""
        self._last_rx_s = now_s  # any valid frame feeds the watchdog
        if frame.type & REPLY_BIT:  # a firmware-to-host type: not a command, whatever its payload
            return [(frame.seq, Nak(command=frame.type, reason=NakReason.UNKNOWN_TYPE))]
        try:
            message = decode_message(frame)
        except MessageError as err:
            return [(frame.seq, Nak(command=frame.type, reason=err.reason))]
        if not isinstance(message, Hello | Home | Move | GetState | Laser | Stop | Heartbeat):
            return [(frame.seq, Nak(command=frame.type, reason=NakReason.UNKNOWN_TYPE))]
        if isinstance(message, Heartbeat):
            self.heartbeats += 1
            return []
        key = (frame.seq, frame.type, frame.payload)
        if not isinstance(message, _IDEMPOTENT) and key == self._last_key:
            self.duplicates += 1  # a retry of what was executed: answer again, do not redo
            assert self._last_reply is not None
            return [(frame.seq, self._last_reply)]
        reply = self._execute(message, now_s)
        self.executed.append(ExecutedCommand(now_s, frame.seq, message, reply))
        if not isinstance(message, _IDEMPOTENT):
            self._last_key, self._last_reply = key, reply
        return [(frame.seq, reply)]

    def _execute(self, message: Command, now_s: float) -> Reply:
        t = message.TYPE
        if isinstance(message, Hello):
            if message.protocol_version != PROTOCOL_VERSION:
                return Nak(command=t, reason=NakReason.VERSION)
            watchdog_ms = round(self.config.watchdog_s * 1000)
            return Version(PROTOCOL_VERSION, self.config.version, watchdog_ms)
        if isinstance(message, GetState):
            return self.state(now_s)
        if isinstance(message, Stop):
            self._halt()
            return Ack(command=t)
        if isinstance(message, Laser) and not message.on:
            self.laser_on = False
            return Ack(command=t)
        if self.estop_pressed:
            return Nak(command=t, reason=NakReason.ESTOP)
        if isinstance(message, Home):
            self.fault, self.fault_joint = Fault.NONE, NO_JOINT
            self.laser_on = False
            self.homed, self.homing = False, True
            self._returning = {
                i for i, q in enumerate(self.measured_counts()) if self._beyond(i, q)
            }
            self._set_target(self.config.home_counts, now_s)
            return Ack(command=t)
        if self.fault is not Fault.NONE:
            return Nak(command=t, reason=NakReason.FAULT, joint=self.fault_joint)
        if isinstance(message, Laser):
            self.laser_on = True
            return Ack(command=t)
        assert isinstance(message, Move)
        if not self.homed:
            return Nak(command=t, reason=NakReason.NOT_HOMED)
        for i, (value, (lo, hi)) in enumerate(zip(message.target, self.limits_counts, strict=True)):
            if not lo <= value <= hi:
                return Nak(command=t, reason=NakReason.LIMIT, joint=i)
        self._set_target(message.target, now_s)
        return Ack(command=t)

    # ---- time -----------------------------------------------------------------------------
    def tick(self, now_s: float) -> list[Outgoing]:
        """Advance to ``now_s``: move the joints, settle, check watchdog, limits and stall.
        Returns the unsolicited fault reports to send."""
        self.joints.advance(max(0.0, now_s - self._last_tick_s))
        self._last_tick_s = now_s
        out: list[Outgoing] = []
        if self._last_rx_s is not None and now_s - self._last_rx_s > self.config.watchdog_s:
            silence_ms = (now_s - self._last_rx_s) * 1e3
            self._last_rx_s = None  # disarmed until the host speaks again
            detail = f"no frame from the host for {silence_ms:.1f} ms"
            out += self._latch(Fault.WATCHDOG, NO_JOINT, now_s, detail)
        measured = self.measured_counts()
        for i, value in enumerate(measured):
            if not self._beyond(i, value):
                self._returning.discard(i)  # back inside: checked again from now on
            # a joint beyond its limit when HOME came (a robot pushed there while off) is let
            # back inside; any other joint beyond a limit, homing or not, is a fault
            elif self.fault is Fault.NONE and not (self.homing and i in self._returning):
                out += self._latch(Fault.LIMIT, i, now_s, f"{JOINT_NAMES[i]} at {value} counts")
        if self.target is not None:
            out += self._check_stall(measured, now_s)
        if self.homing and not self.moving():
            self.homing, self.homed = False, True
            self.events.append(FirmwareEvent(now_s, "homed", ""))
        return out

    def _beyond(self, i: int, value: int) -> bool:
        """Whether joint ``i`` at ``value`` counts is past its limits by more than its slack."""
        lo, hi = self.limits_counts[i]
        slack = self.config.settle_counts[i]
        return not lo - slack <= value <= hi + slack

    def _check_stall(self, measured: Counts, now_s: float) -> list[Outgoing]:
        assert self.target is not None
        for i, (value, target) in enumerate(zip(measured, self.target, strict=True)):
            error = abs(target - value)
            settled = error <= self.config.settle_counts[i]
            if settled or error < self._best_error[i] - self.config.stall_progress_counts:
                self._best_error[i], self._progress_s[i] = error, now_s
            elif now_s - self._progress_s[i] > self.config.stall_timeout_s:
                detail = f"{JOINT_NAMES[i]} stuck {error} counts from its target"
                return self._latch(Fault.STALL, i, now_s, detail)
        return []

    # ---- buttons --------------------------------------------------------------------------
    def press_estop(self, now_s: float) -> list[Outgoing]:
        self.estop_pressed = True
        return self._latch(Fault.ESTOP, NO_JOINT, now_s, "e-stop pressed")

    def release_estop(self) -> None:
        """Release the button; the e-stop fault stays latched until HOME."""
        self.estop_pressed = False

    # ---- state ----------------------------------------------------------------------------
    def measured_counts(self) -> Counts:
        return joints_to_counts(self.joints.joints())

    def moving(self) -> bool:
        if self.target is None:
            return False
        pairs = zip(self.measured_counts(), self.target, self.config.settle_counts, strict=True)
        return any(abs(q - t) > tol for q, t, tol in pairs)

    def state(self, now_s: float) -> State:
        return State(
            joints=self.measured_counts(),
            target=self.target,
            moving=self.moving(),
            laser_on=self.laser_on,
            homed=self.homed,
            estop_pressed=self.estop_pressed,
            fault=self.fault,
            fault_joint=self.fault_joint,
            uptime_ms=self._uptime_ms(now_s),
        )

    def _uptime_ms(self, now_s: float) -> int:
        return int((now_s - self.boot_s) * 1000.0) & 0xFFFFFFFF

    def _set_target(self, target: Counts, now_s: float) -> None:
        self.target = target
        self.joints.command(counts_to_joints(target))
        measured = self.measured_counts()
        self._best_error = [abs(t - q) for t, q in zip(target, measured, strict=True)]
        self._progress_s = [now_s] * 4

    def _halt(self) -> None:
        self.laser_on = False
        self.homing = False
        if self.target is not None:
            here = self.joints.joints()
            self.joints.command(here)
            self.target = joints_to_counts(here)

    def _latch(self, fault: Fault, joint: int, now_s: float, detail: str) -> list[Outgoing]:
        self._halt()
        if self.fault is Fault.NONE:
            self.fault, self.fault_joint = fault, joint
        self.events.append(FirmwareEvent(now_s, "fault", f"{fault.label}: {detail}"))
        self._event_seq = (self._event_seq + 1) & 0xFFFF
        return [(self._event_seq, FaultReport(fault, joint, self._uptime_ms(now_s)))]


def _limit_counts(limits: tuple[float, float], index: int) -> tuple[int, int]:
    """A joint's (lo, hi) limits (mm or rad) in counts."""
    values = [0.0, 0.0, 0.0, 0.0]
    out = []
    for bound in limits:
        values[index] = bound
        out.append(joints_to_counts((values[0], values[1], values[2], values[3]))[index])
    return (out[0], out[1])
