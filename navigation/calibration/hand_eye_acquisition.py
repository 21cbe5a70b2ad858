"""The robot's registration on the devices: the robot moves through joint poses, the tracker
averages its marker and a temporary marker on the emitter at each, hand-eye does the rest.

Whatever the robot (``hardware.interface.Robot``: the twin's, or the real one over serial) and
the tracker, :func:`acquire_hand_eye` asks the :class:`~navigation.calibration.acquisition.Operator`
to fix the temporary marker on the emitter, homes the robot, and at each of the given joint
poses commands it, waits until it reports it has settled, averages ``tracker_frames`` frames of
both markers, and keeps the joints the robot reports there.  A pose where the robot faults, does
not settle in ``settle_timeout_s``, or a marker is missing too often is left out, with the reason
told; fewer than ``min_poses`` poses left stops the registration.  The laser stays off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hardware.interface import DeviceError, Robot
from models.robot import LaserRobot
from navigation.calibration.acquisition import Operator, TrackerFeed, averaged_poses
from navigation.calibration.hand_eye import HandEyeError, HandEyeResult, calibrate_robot_marker
from navigation.calibration.procedure import CalibrationError

MARKERS = ("robot", "ee")  # the robot's marker and the temporary one on the emitter


@dataclass(frozen=True)
class HandEyeAcquisition:
    """How the registration poses are acquired."""

    tracker_frames: int = 120  # averaged per pose: 2 s at 60 Hz
    max_missing_fraction: float = 0.1  # of the frames, either marker missing
    settle_timeout_s: float = 10.0  # for the robot to report it has reached a pose
    min_poses: int = 6  # poses a registration needs


def acquire_hand_eye(
    robot: Robot,
    model: LaserRobot,
    feed: TrackerFeed,
    operator: Operator,
    joints: np.ndarray,
    acquisition: HandEyeAcquisition = HandEyeAcquisition(),
    **fit_options: float | bool,
) -> HandEyeResult:
    """``robot_marker_from_robot_base`` registered from the poses ``joints`` (N, 4; mm, mm, rad,
    rad) through the devices (module doc); ``fit_options`` go to ``calibrate_robot_marker``.
    Raises HandEyeError when too few poses were measured or the fit is refused."""
    operator.request(
        "fix the temporary marker on the laser emitter and keep the robot's working space clear"
    )
    robot.set_laser(False)
    robot.home()
    kept, reasons = [], []
    for i, target in enumerate(np.asarray(joints, dtype=float), start=1):
        try:
            kept.append(_one_pose(robot, feed, tuple(float(v) for v in target), acquisition))
            operator.tell(f"pose {i} of {len(joints)} measured")
        except (CalibrationError, DeviceError) as exc:
            reasons.append(f"pose {i}: {exc}")
            operator.tell(f"pose {i} of {len(joints)} left out: {exc}")
    if len(kept) < acquisition.min_poses:
        raise HandEyeError(
            f"{len(kept)} of {len(joints)} poses measured, {acquisition.min_poses} needed: "
            + "; ".join(reasons)
        )
    reported, robot_marker, ee_marker = (np.array(column) for column in zip(*kept, strict=True))
    return calibrate_robot_marker(model, reported, robot_marker, ee_marker, **fit_options)


def _one_pose(robot: Robot, feed: TrackerFeed, target, acquisition: HandEyeAcquisition):
    """(reported joints, tracker_from_robot_marker, tracker_from_ee_marker) at ``target``."""
    robot.move_to(target)
    deadline = feed.clock.now_s() + acquisition.settle_timeout_s
    state = robot.state()
    while state.moving or state.target is None:
        if not state.ok:
            raise DeviceError(f"robot fault {state.fault}: {state.fault_detail}")
        if feed.clock.now_s() > deadline:
            raise DeviceError(f"the robot did not settle in {acquisition.settle_timeout_s:g} s")
        feed.next_frame()
        state = robot.state()
    if not state.ok:
        raise DeviceError(f"robot fault {state.fault}: {state.fault_detail}")
    poses = averaged_poses(
        feed, MARKERS, acquisition.tracker_frames, acquisition.max_missing_fraction
    )
    return np.array(state.joints), poses["robot"], poses["ee"]
