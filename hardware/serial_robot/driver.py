"""The real laser robot over its serial protocol: a ``hardware.interface.Robot``.

``SerialRobot("socket://127.0.0.1:5000")`` or ``SerialRobot("/dev/ttyACM0")``: any URL
``serial.serial_for_url`` opens.  Joint values are ``(j1_mm, j2_mm, j3_rad, j4_rad)`` and travel
as µm / µrad counts (``docs/serial-protocol.md``).  Every call either completes or raises
:class:`~hardware.interface.DeviceError` within a bounded time (reply timeout times attempts);
none hangs on a dead or unplugged port.
"""

from __future__ import annotations

import logging
import math
import time
from types import TracebackType
from typing import Self

from hardware.clock import MonotonicClock
from hardware.interface import Clock, DeviceError, RobotState
from hardware.protocol import (
    NO_JOINT,
    PROTOCOL_VERSION,
    Ack,
    Command,
    Fault,
    FaultReport,
    GetState,
    Hello,
    Home,
    Laser,
    Move,
    Nak,
    Reply,
    State,
    Stop,
    Version,
    counts_to_joints,
    joints_to_counts,
)
from hardware.serial_robot.heartbeat import Heartbeat
from hardware.serial_robot.link import Link, LinkStats
from models.robot import JOINT_NAMES, LaserRobot

__all__ = ["SerialRobot", "check_joint_targets"]

log = logging.getLogger(__name__)

Joints = tuple[float, float, float, float]


def check_joint_targets(joints: Joints, robot: LaserRobot) -> Joints:
    """``joints`` as floats if all four are finite and within ``robot.joint_limits()``.

    Raises
    ------
    ValueError
        Naming the first joint that is not a finite value within its limits.
    """
    values = tuple(joints)
    if len(values) != len(JOINT_NAMES):
        raise ValueError(f"expected {len(JOINT_NAMES)} joint targets, got {len(values)}")
    limits = robot.joint_limits()
    out = []
    for name, value in zip(JOINT_NAMES, values, strict=True):
        v = float(value)
        lo, hi = limits[name]
        unit = "mm" if LaserRobot.is_prismatic(name) else "rad"
        if not math.isfinite(v):
            raise ValueError(f"{name}: target {v} is not finite")
        if not lo <= v <= hi:
            raise ValueError(
                f"{name}: target {v:.6g} {unit} outside its limits [{lo:.6g}, {hi:.6g}]"
            )
        out.append(v)
    return (out[0], out[1], out[2], out[3])


class SerialRobot:
    """The laser robot's firmware at ``url``, driven through the serial protocol.

    Parameters
    ----------
    url : a serial device or pty path, or ``socket://HOST:PORT``.
    robot : the robot (its joint limits are checked before any target is sent); default the
        catalogue's ``bartlab_4dof``.
    clock : stamps the states; default ``time.monotonic``.
    reply_timeout_s, retries : per-attempt wait for a reply (s) and resends after the first.
    heartbeat_period_s : period (s) of the heartbeat; must be under half the firmware's watchdog.
    home_timeout_s : how long :meth:`home` waits for the robot to report itself homed (s).
    poll_period_s : state polling period (s) while homing.
    """

    def __init__(
        self,
        url: str,
        robot: LaserRobot | None = None,
        *,
        baudrate: int = 115200,
        clock: Clock | None = None,
        reply_timeout_s: float = 0.05,
        retries: int = 5,
        heartbeat_period_s: float = 0.025,
        home_timeout_s: float = 30.0,
        poll_period_s: float = 0.02,
    ) -> None:
        if robot is None:
            from models.catalogue import load_part

            robot = load_part("robots", "bartlab_4dof")
        self.robot = robot
        self.url = url
        self.clock: Clock = clock or MonotonicClock()
        self.heartbeat_period_s = heartbeat_period_s
        self.home_timeout_s = home_timeout_s
        self.poll_period_s = poll_period_s
        self.link = Link(
            url,
            baudrate=baudrate,
            reply_timeout_s=reply_timeout_s,
            retries=retries,
            on_fault=self._on_fault,
        )
        self.version: Version | None = None
        self.last_fault_report: FaultReport | None = None
        self._heartbeat: Heartbeat | None = None

    # ---- session --------------------------------------------------------------------------
    def connect(self) -> None:
        """Open the port, greet the firmware (HELLO) and start the heartbeat.

        Raises DeviceError if the port cannot be opened, nothing answers, or the firmware
        speaks another protocol version or has a watchdog the heartbeat cannot keep up with.
        Connecting again after the link was lost (the cable re-plugged) opens the port anew.
        """
        if self.link.is_open and self.link.lost is None:
            return
        self.disconnect()
        self.link.open()
        try:
            reply = self._expect(Hello(), Version)
            assert isinstance(reply, Version)
            if reply.protocol_version != PROTOCOL_VERSION:
                raise DeviceError(
                    f"robot at {self.url} speaks protocol {reply.protocol_version}, "
                    f"this driver {PROTOCOL_VERSION}"
                )
            if reply.watchdog_ms / 1000.0 < 2.0 * self.heartbeat_period_s:
                raise DeviceError(
                    f"robot watchdog of {reply.watchdog_ms} ms is too short for a heartbeat "
                    f"every {self.heartbeat_period_s * 1e3:.0f} ms"
                )
            self.version = reply
            self._heartbeat = Heartbeat(self.link, self.heartbeat_period_s)
            self._heartbeat.start()
        except BaseException:
            self.link.close()
            raise
        log.info("robot at %s: firmware %s", self.url, ".".join(map(str, reply.firmware)))

    def disconnect(self) -> None:
        """Stop the heartbeat and close the port (the firmware's watchdog then stops the robot
        and turns the laser off).  Safe to call more than once."""
        if self._heartbeat is not None:
            self._heartbeat.stop()
            self._heartbeat = None
        self.link.close()

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.stop()
        except DeviceError:
            if exc is None:
                raise  # say so: the laser may still be on until the watchdog trips
            log.warning("robot at %s: stop on exit failed", self.url, exc_info=True)
        finally:
            self.disconnect()

    # ---- commands -------------------------------------------------------------------------
    def home(self) -> None:
        """Drive to the reference position (clearing latched faults); blocks until the firmware
        reports itself homed and settled, or raises DeviceError (fault, or ``home_timeout_s``)."""
        self._expect(Home(), Ack)
        deadline = time.monotonic() + self.home_timeout_s
        while True:
            state = self._get_state()
            if state.fault is not Fault.NONE:
                raise DeviceError(f"robot homing failed: {_fault_text(state)}")
            if state.homed and not state.moving:
                return
            if time.monotonic() > deadline:
                self._try_stop()
                raise DeviceError(f"robot not homed after {self.home_timeout_s} s")
            time.sleep(self.poll_period_s)

    def move_to(self, joints: Joints) -> None:
        """Command joint targets (mm, mm, rad, rad); returns once the firmware has accepted them.

        Raises ValueError naming the joint for a target outside its limits (nothing is sent),
        DeviceError if the firmware refuses or does not answer.
        """
        targets = check_joint_targets(joints, self.robot)
        self._expect(Move(target=joints_to_counts(targets)), Ack)

    def state(self) -> RobotState:
        """The robot's report of itself, stamped when it arrived.  Raises DeviceError if none."""
        state = self._get_state()
        return RobotState(
            joints=counts_to_joints(state.joints),
            target=counts_to_joints(state.target) if state.target is not None else None,
            moving=state.moving,
            laser_on=state.laser_on,
            fault=state.fault.label,
            timestamp_s=self.clock.now_s(),
            fault_detail=_fault_text(state) if state.fault is not Fault.NONE else "",
        )

    def set_laser(self, on: bool) -> None:
        """Switch the aiming laser; DeviceError if the firmware refuses (a latched fault)."""
        self._expect(Laser(on=bool(on)), Ack)

    def stop(self) -> None:
        """Stop motion where the joints are and turn the laser off."""
        self._expect(Stop(), Ack)

    # ---- looking in -----------------------------------------------------------------------
    def link_stats(self) -> LinkStats:
        return self.link.stats()

    # ---- inside ---------------------------------------------------------------------------
    def _get_state(self) -> State:
        reply = self._expect(GetState(), State)
        assert isinstance(reply, State)
        return reply

    def _expect(self, command: Command, expect: type) -> Reply:
        if self._heartbeat is not None and self._heartbeat.error is not None:
            raise DeviceError(str(self._heartbeat.error))
        reply = self.link.transact(command, expect)
        if isinstance(reply, Nak):
            joint = f" ({JOINT_NAMES[reply.joint]})" if reply.joint != NO_JOINT else ""
            raise DeviceError(
                f"robot refused {type(command).__name__}: {reply.reason.name.lower()}{joint}"
            )
        return reply

    def _try_stop(self) -> None:
        try:
            self.stop()
        except DeviceError:
            log.warning("robot at %s: stop failed", self.url, exc_info=True)

    def _on_fault(self, report: FaultReport) -> None:
        self.last_fault_report = report
        log.warning("robot at %s reports fault %s", self.url, report.fault.label)


def _fault_text(state: State) -> str:
    parts = [state.fault.label or "no fault"]
    if state.fault_joint != NO_JOINT:
        parts.append(f"on {JOINT_NAMES[state.fault_joint]}")
    if state.estop_pressed:
        parts.append("(e-stop pressed)")
    return " ".join(parts)
