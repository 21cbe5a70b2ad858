"""``distalnav register-robot`` on the devices: the hand-eye protocol through the interface.

``--robot serial:URL`` drives the real robot (or the firmware emulator) and the twin mirrors the
joints it reports; ``--tracker ndi:WHERE`` (with ``[tracker.ndi] ee_rom`` for the temporary
marker) reads a real tracker; the others are the twin's, in the registration scene with the
temporary marker on the emitter.  Navigation sees only the robot's reported joints and the
tracker's frames (``navigation.calibration.hand_eye_acquisition``); with the twin's tracker the
result is also scored against the twin's truth, which follows a mirrored robot too.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from hardware.console import ConsoleOperator
from hardware.interface import Robot, Tracker
from models.scenario import Scenario
from navigation.calibration.acquisition import TrackerFeed
from navigation.calibration.hand_eye import HandEyeResult
from navigation.calibration.hand_eye_acquisition import (
    MARKERS,
    HandEyeAcquisition,
    acquire_hand_eye,
)
from sim.backends.clock import SimClock
from sim.backends.devices import real_tracker
from sim.backends.pose_tracker import SimPoseTracker
from sim.backends.robot import SimRobot
from sim.procedure.registration import (
    HandEyeProtocol,
    hand_eye_scene,
    registration_joints,
    score,
    true_laser_from_ee_marker,
    true_robot_marker_from_robot_base,
)
from sim.scene.tracker import world_from_tracker


class TwinStaff:
    """The twin's staff: the temporary marker is on the emitter from the start."""

    def __init__(self) -> None:
        self.told: list[str] = []

    def request(self, instruction: str) -> None:
        pass

    def tell(self, message: str) -> None:
        self.told.append(message)


@dataclass(frozen=True)
class BenchRegistration:
    """A registration on the devices, and its scores where the twin's tracker measured."""

    result: HandEyeResult
    scores: dict
    devices: dict[str, str]


def register_on_devices(
    scenario: Scenario,
    *,
    seed: int = 0,
    robot_url: str | None = None,
    tracker: str = "sim",
    operator=None,
    protocol: HandEyeProtocol | None = None,
) -> BenchRegistration:
    """The robot marker's registration through the devices named (module doc).  ``operator``:
    the twin's staff with the twin's devices, else a person at the console.  Raises
    HandEyeError (too few poses, a refused fit) or DeviceError."""
    protocol = protocol or HandEyeProtocol()
    he = hand_eye_scene(scenario, protocol.ee_marker)
    data = he.make_data()
    rng = np.random.default_rng([seed, 3])
    clock = SimClock(data)
    part = he.scene.parts.robot
    twin_robot = SimRobot(he.model, data, part, clock)
    robot: Robot = twin_robot
    if robot_url is not None:
        from hardware.devices import open_robot
        from sim.backends.mirrored_robot import MirroredRobot

        robot = MirroredRobot(open_robot(f"serial:{robot_url}", part), twin_robot)
    source: Tracker = (
        _twin_tracker(he, data, rng, clock)
        if tracker == "sim"
        else real_tracker(tracker, he.scene.parts, clock, scenario.tracker.ndi)
    )
    twin_only = robot_url is None and tracker == "sim"
    if operator is None:
        operator = TwinStaff() if twin_only else ConsoleOperator()
    period_s = 1.0 / he.scene.parts.pose_tracker.frame_rate_hz
    feed = TrackerFeed(source, clock, _stepper(he.model, data, period_s, real=not twin_only))
    joints = registration_joints(he.scene, protocol, rng)
    acquisition = HandEyeAcquisition(tracker_frames=protocol.tracker_frames)
    with contextlib.ExitStack() as stack:
        if hasattr(source, "close"):
            stack.callback(source.close)
        stack.enter_context(robot)
        result = acquire_hand_eye(robot, part, feed, operator, joints, acquisition)
    scores = {}
    if tracker == "sim":
        truth = true_robot_marker_from_robot_base(he.model, data)
        scores = score(he.scene, result, truth, true_laser_from_ee_marker(he.model, data))
    devices = {"robot": f"serial:{robot_url}" if robot_url else "sim", "tracker": tracker}
    return BenchRegistration(result, scores, devices)


def _twin_tracker(he, data, rng, clock) -> SimPoseTracker:
    markers = {"robot": he.scene.parts.markers["robot"], "ee": he.ee_marker}
    return SimPoseTracker(
        he.model,
        data,
        he.scene.parts.pose_tracker,
        world_from_tracker(he.scene.scenario.tracker),
        markers,
        rng,
        clock,
        tracked=MARKERS,
    )


def _stepper(model, data, period_s: float, *, real: bool):
    """One tracker period of the twin's physics (the servos move), and of real time with a
    real device in the loop."""
    steps = max(1, round(period_s / model.opt.timestep))

    def step() -> None:
        for _ in range(steps):
            mujoco.mj_step(model, data)
        if real:
            time.sleep(period_s)

    return step
