"""The registration on devices, with fake devices: a faulting pose is left out, too few refuse."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.interface import DeviceError, RobotState, TrackerFrame
from models.catalogue import load_part
from navigation.calibration.acquisition import TrackerFeed
from navigation.calibration.hand_eye import HandEyeError
from navigation.calibration.hand_eye_acquisition import HandEyeAcquisition, acquire_hand_eye

from .fake_clock import Clock


class Robot:
    """Settles at once; faults at the poses in ``faulting``; never settles at ``stuck``."""

    def __init__(self, faulting=(), stuck=()) -> None:
        self.faulting, self.stuck, self.moves, self.target = set(faulting), set(stuck), 0, None
        self.laser = None

    def set_laser(self, on: bool) -> None:
        self.laser = on

    def home(self) -> None:
        self.target = (0.0, 0.0, 0.0, 0.0)

    def move_to(self, joints) -> None:
        self.moves += 1
        if self.moves in self.faulting:
            raise DeviceError(f"NAK limit on pose {self.moves}")
        self.target = tuple(joints)

    def state(self) -> RobotState:
        moving = self.moves in self.stuck
        return RobotState(self.target, self.target, moving, False, None, 0.0)


class Tracker:
    def __init__(self, clock: Clock) -> None:
        self.clock = clock

    def poll(self) -> TrackerFrame:
        return TrackerFrame(self.clock.now_s(), {"robot": np.eye(4), "ee": np.eye(4)})


class Staff:
    def __init__(self) -> None:
        self.requests, self.told = [], []

    def request(self, instruction: str) -> None:
        self.requests.append(instruction)

    def tell(self, message: str) -> None:
        self.told.append(message)


def _joints(n: int) -> np.ndarray:
    return np.column_stack([np.zeros(n), np.zeros(n), np.linspace(-0.2, 0.2, n), np.zeros(n)])


def test_poses_that_fault_or_do_not_settle_are_left_out_and_too_few_refuse():
    clock, staff = Clock(), Staff()
    robot = Robot(faulting={2}, stuck={3})
    feed = TrackerFeed(Tracker(clock), clock, clock.tick)
    acquisition = HandEyeAcquisition(tracker_frames=3, settle_timeout_s=0.5, min_poses=6)
    with pytest.raises(HandEyeError, match="5 of 7 poses measured, 6 needed") as err:
        acquire_hand_eye(robot, load_part("robots", "bartlab_4dof"), feed, staff, _joints(7),
                         acquisition)  # fmt: skip
    assert "pose 2: NAK limit" in str(err.value) and "did not settle in 0.5 s" in str(err.value)
    assert "temporary marker on the laser emitter" in staff.requests[0]
    assert robot.laser is False  # the laser is kept off throughout
    assert staff.told[1] == "pose 2 of 7 left out: NAK limit on pose 2"
