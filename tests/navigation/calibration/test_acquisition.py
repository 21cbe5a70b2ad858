"""The plate protocol on devices, with fake devices: averaging, stale frames, retakes, refusal."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hardware.interface import TrackerFrame, XrayShot
from navigation.calibration.acquisition import PlateAcquisition, acquire_plate_shots
from navigation.calibration.beads import detect_beads
from navigation.calibration.procedure import CalibrationError
from navigation.geometry import make_transform

from .fake_clock import Clock


class Tracker:
    """Noisy poses about ``truth`` (white, seeded); a frame stamped before now shows ``old``
    (the plate where it was); ``hidden`` frames miss the plate."""

    def __init__(self, clock: Clock, truth: dict, rng, hidden_every: int = 0) -> None:
        self.clock, self.truth, self.rng, self.hidden_every = clock, truth, rng, hidden_every
        self.polls = 0

    def poll(self) -> TrackerFrame:
        self.polls += 1
        poses = {}
        for name, pose in self.truth.items():
            turn = Rotation.from_rotvec(self.rng.normal(0, 1e-3, 3)).as_matrix()
            poses[name] = make_transform(
                turn @ pose[:3, :3], pose[:3, 3] + self.rng.normal(0, 0.1, 3)
            )
        missing = {}
        if self.hidden_every and self.polls % self.hidden_every == 0:
            del poses["plate"]
            missing["plate"] = "marker not visible to the tracker"
        return TrackerFrame(self.clock.now_s(), poses, missing)


def _beads(n: int) -> np.ndarray:
    image = np.full((256, 256), 40000, np.uint16)
    for k in range(n):
        cv2.circle(image, (30 + (k % 5) * 45, 30 + (k // 5) * 45), 5, 10000, -1)
    return cv2.GaussianBlur(image, (0, 0), 1.0)


class Imager:
    def __init__(self, beads: list[int]) -> None:
        self.beads = list(beads)

    def acquire(self) -> XrayShot:
        return XrayShot(image=_beads(self.beads.pop(0)), timestamp_s=0.0)


class Operator:
    def __init__(self) -> None:
        self.requests: list[str] = []
        self.told: list[str] = []

    def request(self, instruction: str) -> None:
        self.requests.append(instruction)

    def tell(self, message: str) -> None:
        self.told.append(message)


TRUTH = {
    "plate": make_transform(Rotation.from_euler("x", 20, degrees=True).as_matrix(), [0, 0, 1500.0]),
    "carm": make_transform(np.eye(3), [200.0, -50.0, 1400.0]),
}


def test_the_poses_are_averaged_over_the_frames_and_each_pose_is_asked_for():
    clock, operator = Clock(), Operator()
    tracker = Tracker(clock, TRUTH, np.random.default_rng(1))
    acquisition = PlateAcquisition(n_poses=2, tracker_frames=400)
    shots = acquire_plate_shots(Imager([16, 16]), tracker, clock, operator, clock.tick, acquisition)
    assert len(shots) == 2 and len(operator.requests) == 2 and "pose 2 of 2" in operator.requests[1]
    for shot in shots:
        # 0.1 mm per axis per frame, 400 frames: the mean within 4 sigma of 0.005 mm
        np.testing.assert_allclose(shot.tracker_from_plate_marker[:3, 3], [0, 0, 1500.0], atol=0.02)
        angle = Rotation.from_matrix(
            shot.tracker_from_carm_marker[:3, :3].T @ TRUTH["carm"][:3, :3]
        ).magnitude()
        assert angle < 2e-4
    assert operator.told == ["pose 1 of 2 taken", "pose 2 of 2 taken"]


def test_a_shot_with_too_few_beads_is_retaken_with_the_reason():
    clock, operator = Clock(), Operator()
    tracker = Tracker(clock, TRUTH, np.random.default_rng(2))
    acquisition = PlateAcquisition(n_poses=1, tracker_frames=20)
    (shot,) = acquire_plate_shots(
        Imager([3, 16]), tracker, clock, operator, clock.tick, acquisition
    )
    assert len(detect_beads(shot.image).centres_px) == 16  # the retake's shot
    assert "(take 2)" in operator.requests[1]
    assert "3 beads, fewer than 10" in operator.told[0] and "again" in operator.told[0]


def test_a_marker_missing_too_often_fails_every_take_and_stops_with_the_reasons():
    clock, operator = Clock(), Operator()
    tracker = Tracker(clock, TRUTH, np.random.default_rng(3), hidden_every=3)  # 1 frame in 3
    acquisition = PlateAcquisition(n_poses=2, tracker_frames=30, max_retakes=1)
    with pytest.raises(CalibrationError, match="pose 1 failed 2 takes") as err:
        acquire_plate_shots(Imager([16] * 4), tracker, clock, operator, clock.tick, acquisition)
    assert "plate marker was tracked in 20 of 30 frames: marker not visible" in str(err.value)


def test_a_frame_from_before_the_plate_was_placed_is_not_averaged():
    """A tracker polled twice per period repeats its frame, and its first frame is stamped at
    the moment the operator said the plate was placed: neither counts."""
    clock, operator = Clock(), Operator()
    tracker = Tracker(clock, TRUTH, np.random.default_rng(4))
    ticks = iter([False, True] * 100)

    def half_tick() -> None:
        if next(ticks):
            clock.tick()

    acquisition = PlateAcquisition(n_poses=1, tracker_frames=10)
    acquire_plate_shots(Imager([16]), tracker, clock, operator, half_tick, acquisition)
    assert tracker.polls == 20  # the frame at the placing, 10 new frames, 9 repeats between
