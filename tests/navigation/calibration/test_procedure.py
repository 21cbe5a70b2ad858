"""Seed 000's calibration from rendered, tracked plate shots: the figures, the OpenCV baseline,
and every bad input refused or worked around with its reason."""

from __future__ import annotations

import numpy as np
import pytest

from models.scenario import load_scenario
from navigation.calibration.beads import detect_beads
from navigation.calibration.procedure import (
    CalibrationError,
    PlateShot,
    calibrate_from_plate_shots,
)
from sim.procedure.carm_calibration import PlateProtocol, opencv_baseline, score, take_plate_shots
from sim.scene import build_scene


@pytest.fixture(scope="module")
def setup():
    scene = build_scene(load_scenario())
    shots, truth = take_plate_shots(scene, PlateProtocol(), np.random.default_rng(0))
    return scene, shots, truth


@pytest.fixture(scope="module")
def result(setup):
    scene, shots, _ = setup
    return calibrate_from_plate_shots(shots, scene.parts.plate)


def test_calibration_reaches_the_figures_of_the_issue(setup, result):
    scene, _, truth = setup
    scores = score(result, truth, scene)
    assert result.calibration.reprojection_rms_px <= 0.3
    assert result.n_points >= 150  # seed 000: ~200 points in 8 poses
    assert scores["focal_error_pct"] <= 0.5
    assert scores["carm_marker_from_xray_error_mm"] <= 0.2
    assert scores["carm_marker_from_xray_error_deg"] <= 0.05
    assert len(result.poses) == 8 and all(p.skipped_reason is None for p in result.poses)


def test_ours_is_at_least_as_accurate_as_opencv_on_the_same_detections(setup, result):
    scene, shots, truth = setup
    ours = score(result, truth, scene)
    baseline = opencv_baseline(shots, scene.parts.plate, truth)
    assert ours["focal_error_pct"] <= baseline["opencv_focal_error_pct"]
    assert ours["principal_point_error_px"] <= baseline["opencv_principal_point_error_px"]
    assert result.calibration.reprojection_rms_px <= baseline["opencv_reprojection_rms_px"]


def _occlude(shot: PlateShot, fraction: float) -> PlateShot:
    """A lead sheet over ``fraction`` of the plate's width, on the left of the image."""
    image = shot.image.copy()
    centres = detect_beads(image).centres_px
    (left, top), (right, bottom) = centres.min(axis=0) - 15, centres.max(axis=0) + 15
    cut = int(left + fraction * (right - left))
    image[int(top) : int(bottom), int(left) : cut] = 0
    return PlateShot(image, shot.tracker_from_plate_marker, shot.tracker_from_carm_marker)


def test_a_plate_forty_percent_occluded_still_calibrates_from_the_rest(setup, result):
    scene, shots, truth = setup
    occluded = calibrate_from_plate_shots([_occlude(s, 0.4) for s in shots], scene.parts.plate)
    scores = score(occluded, truth, scene)
    assert occluded.n_points < result.n_points
    assert occluded.calibration.reprojection_rms_px <= 0.3
    assert scores["focal_error_pct"] <= 0.5
    assert scores["carm_marker_from_xray_error_mm"] <= 0.5


def test_too_few_beads_is_refused_with_the_count(setup):
    scene, shots, _ = setup
    with pytest.raises(CalibrationError, match=r"too few beads: \d+ in 2 of 2 poses, need 60"):
        calibrate_from_plate_shots(shots[:2], scene.parts.plate)


BAD_SHOTS = {40000: "blank image", 65535: "saturated"}  # a uniform image at this level: why


def _uniform(shot: PlateShot, level: int) -> PlateShot:
    image = np.full_like(shot.image, level)
    return PlateShot(image, shot.tracker_from_plate_marker, shot.tracker_from_carm_marker)


def test_blank_or_saturated_shots_are_skipped_with_their_reason(setup):
    """All shots bad: refused with the reason; the first blank and the second saturated: both
    skipped with their reasons, the calibration made from the next four (one calibration for
    both kinds, as each costs seconds)."""
    scene, shots, _ = setup
    for level, reason in BAD_SHOTS.items():
        with pytest.raises(CalibrationError, match=reason):
            calibrate_from_plate_shots([_uniform(s, level) for s in shots], scene.parts.plate)
    bad = [_uniform(shot, level) for shot, level in zip(shots, BAD_SHOTS, strict=False)]
    mixed = calibrate_from_plate_shots([*bad, *shots[len(bad) : 6]], scene.parts.plate)
    for pose, reason in zip(mixed.poses, BAD_SHOTS.values(), strict=False):
        assert reason in pose.skipped_reason
        assert pose.n_points == 0
    assert all(pose.n_points >= 20 for pose in mixed.poses[len(bad) :])  # of 25 beads each
