"""A real robot in the loop, mirrored by the twin (``--robot serial:URL``).

Commands go to the real robot (any ``hardware.interface.Robot``, e.g. the serial driver); every
state it reports is written into the twin's robot joints, so the twin's laser beam, the drill
sensor and the scoring follow the joints the robot reports, and ``history`` keeps commanded
against reported for the recording
(session time in s, commanded and reported joints in mm, mm, rad, rad).
"""

from __future__ import annotations

from hardware.interface import Robot, RobotState
from sim.backends.robot import SimRobot


class MirroredRobot:
    """``hardware.interface.Robot`` forwarding to ``real`` and mirroring it in ``twin_robot``."""

    def __init__(self, real: Robot, twin_robot: SimRobot) -> None:
        self.real, self.twin = real, twin_robot
        self.laser_on = False
        self.history: list[tuple[float, tuple | None, tuple]] = []
        self.commands = twin_robot.commands

    def connect(self) -> None:
        self.real.connect()
        self.real.home()  # clears a latched fault of an earlier session
        self.state()

    def home(self) -> None:
        self.real.home()

    def move_to(self, joints) -> None:
        self.real.move_to(tuple(joints))
        self.commands.append(("move", tuple(joints)))

    def state(self) -> RobotState:
        state = self.real.state()
        self.twin.mirror(state.joints)
        self.laser_on = state.laser_on
        self.history.append((self.twin.clock.now_s(), state.target, state.joints))
        return state

    def set_laser(self, on: bool) -> None:
        self.real.set_laser(on)
        self.laser_on = bool(on)
        self.commands.append(("laser", (self.laser_on,)))

    def stop(self) -> None:
        self.laser_on = False
        self.real.stop()

    def disconnect(self) -> None:
        self.laser_on = False
        self.real.disconnect()

    def __enter__(self) -> MirroredRobot:
        self.connect()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self.stop()
        finally:
            self.disconnect()


__all__ = ["MirroredRobot"]
