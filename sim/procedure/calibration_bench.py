"""``distalnav calibrate`` on the devices: seed 000's plate protocol through ``hardware.interface``.

Each device named on the command line is the real one (``--carm video:|dicom:``, ``--tracker
camera:|ndi:``) and a person places the plate when the console asks; the others are the twin's,
in a scene with the leg out of the beam, where the twin's technician places the plate in the
protocol's poses.  Navigation sees only the devices' shots and frames
(``navigation.calibration.acquisition``); with every device the twin's, the result is also scored
against the twin's truth.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from hardware.console import ConsoleOperator
from hardware.devices import open_carm
from hardware.interface import Tracker, XrayImager
from models.scenario import Scenario
from navigation.calibration.acquisition import MARKERS, PlateAcquisition, acquire_plate_shots
from navigation.calibration.procedure import CarmCalibrationResult, calibrate_from_plate_shots
from sim.backends.clock import SimClock
from sim.backends.devices import real_tracker
from sim.backends.pose_tracker import SimPoseTracker
from sim.backends.xray_imager import SimXrayImager
from sim.procedure.carm_calibration import (
    PlateProtocol,
    calibration_data,
    plate_poses,
    score,
    truth_of,
)
from sim.scene import build_scene, names
from sim.scene.state import place_mocap
from sim.scene.tracker import world_from_tracker
from sim.xray.render import world_from_xray


class TwinTechnician:
    """The twin's technician: at each request the plate goes to the protocol's next pose."""

    def __init__(self, scene, data, protocol: PlateProtocol, rng: np.random.Generator) -> None:
        self.scene, self.data = scene, data
        iso = np.array(scene.scenario.carm.isocentre_mm) + [scene.scenario.carm.slide_mm, 0, 0]
        self.poses = plate_poses(world_from_xray(scene.model, data), iso, protocol, rng)
        self.told: list[str] = []
        self._next = 0

    def request(self, instruction: str) -> None:
        pose = self.poses[self._next % len(self.poses)]
        self._next += 1
        place_mocap(self.scene.model, self.data, names.PLATE, pose)
        mujoco.mj_forward(self.scene.model, self.data)

    def tell(self, message: str) -> None:
        self.told.append(message)


@dataclass(frozen=True)
class BenchCalibration:
    """A calibration on the devices: navigation's result, and its scores where the twin knows the
    truth (every device the twin's), else empty."""

    result: CarmCalibrationResult
    scores: dict
    devices: dict[str, str]
    image_size_px: tuple[int, int]  # the shots' (width, height)


def calibrate_on_devices(
    scenario: Scenario,
    *,
    carm: str = "sim",
    tracker: str = "sim",
    operator=None,
    protocol: PlateProtocol | None = None,
) -> BenchCalibration:
    """Seed 000's calibration through the devices ``carm`` and ``tracker`` name (module doc).

    ``operator``: who places the plate (default: the twin's technician when both devices are the
    twin's, else a :class:`ConsoleOperator`).  Raises CalibrationError with the reason.
    """
    protocol = protocol or PlateProtocol()
    scene = build_scene(scenario)
    data = calibration_data(scene)
    rng = np.random.default_rng([scenario.seed, 2])
    clock = SimClock(data)
    twin_only = carm == "sim" and tracker == "sim"
    operator = operator or (
        TwinTechnician(scene, data, protocol, rng) if twin_only else ConsoleOperator()
    )
    imager: XrayImager = (
        SimXrayImager(scene, data, scenario.xray, rng, clock)
        if carm == "sim"
        else open_carm(carm, clock)
    )
    source: Tracker = (
        _twin_tracker(scene, data, rng, clock)
        if tracker == "sim"
        else real_tracker(tracker, scene.parts, clock, scenario.tracker.ndi)
    )
    period_s = 1.0 / scene.parts.pose_tracker.frame_rate_hz
    acquisition = PlateAcquisition(n_poses=protocol.n_poses, tracker_frames=protocol.tracker_frames)
    with contextlib.ExitStack() as stack:
        for device in (imager, source):
            if hasattr(device, "close"):
                stack.callback(device.close)
        tick = _ticker(data, period_s, twin_only)
        shots = acquire_plate_shots(imager, source, clock, operator, tick, acquisition)
    result = calibrate_from_plate_shots(shots, scene.parts.plate)
    scores = score(result, truth_of(scene, data, scenario.xray), scene) if twin_only else {}
    size = shots[0].image.shape[::-1]
    return BenchCalibration(result, scores, {"carm": carm, "tracker": tracker}, size)


def _twin_tracker(scene, data, rng, clock) -> SimPoseTracker:
    return SimPoseTracker(
        scene.model,
        data,
        scene.parts.pose_tracker,
        world_from_tracker(scene.scenario.tracker),
        scene.parts.markers,
        rng,
        clock,
        tracked=MARKERS,
    )


def _ticker(data, period_s: float, twin_only: bool):
    """One tracker period: simulated time in the twin, a real wait with any real device."""

    def tick() -> None:
        data.time += period_s
        if not twin_only:
            time.sleep(period_s)

    return tick
