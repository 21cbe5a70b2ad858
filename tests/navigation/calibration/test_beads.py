"""Bead detection on rendered shots of the calibration plate (the twin renders, tests only)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.carm import XrayExposure
from models.materials import load_attenuation_table
from models.scenario import load_scenario
from navigation.calibration.beads import BeadDetections, detect_beads
from sim.procedure.carm_calibration import calibration_data, render_plate_shot
from sim.scene import build_scene
from sim.xray.detector import OPEN_FIELD_LEVEL
from sim.xray.render import XrayRenderer

# Columns: plate x, y, z in world at rest (sim/scene/tools.py: x = world x, z = world +y, bead face
# toward the source).
REST = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _shot(scene, renderer, rotation, centre_mm, seed):
    """(image, ideal pixel projections of the bead centres) of the plate posed in world."""
    world_from_plate = np.eye(4)
    world_from_plate[:3, :3] = rotation @ REST
    world_from_plate[:3, 3] = centre_mm
    image, xray_from_plate = render_plate_shot(
        scene,
        calibration_data(scene),
        renderer,
        world_from_plate,
        XrayExposure(),
        np.random.default_rng(seed),
    )
    centres = scene.parts.plate.bead_centres_mm()
    in_xray = centres @ xray_from_plate[:3, :3].T + xray_from_plate[:3, 3]
    uvw = in_xray @ scene.parts.carm.intrinsics().T
    return image, uvw[:, :2] / uvw[:, 2:3]


@pytest.fixture(scope="module")
def ideal_shot():
    """A tilted plate near the isocentre, noise on, distortion off."""
    scene = build_scene(load_scenario())
    renderer = XrayRenderer(scene.parts.carm, load_attenuation_table(), distortion=False)
    rotation = Rotation.from_euler("xy", [20.0, -15.0], degrees=True).as_matrix()
    image, truth = _shot(scene, renderer, rotation, [30.0, 20.0, 905.0], seed=0)
    return image, truth, scene.parts.plate


def _errors(detections: BeadDetections, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    distance = np.linalg.norm(detections.centres_px[:, None] - truth[None], axis=2)
    return distance.argmin(axis=1), distance.min(axis=1)


def test_finds_every_bead_once(ideal_shot):
    image, truth, _ = ideal_shot
    detections = detect_beads(image)
    assert len(detections) == 25
    nearest, _ = _errors(detections, truth)
    assert sorted(nearest) == list(range(25))


def test_centres_are_subpixel_accurate(ideal_shot):
    image, truth, _ = ideal_shot
    _, error = _errors(detect_beads(image), truth)
    assert error.mean() < 0.1
    assert error.max() < 0.25


def test_sizes_separate_large_from_small(ideal_shot):
    image, truth, plate = ideal_shot
    detections = detect_beads(image)
    nearest, _ = _errors(detections, truth)
    large = plate.bead_diameters_mm()[nearest] > plate.bead_diameter_mm
    assert large.sum() == len(plate.large_beads)
    assert detections.diameters_px[large].min() > 1.3 * detections.diameters_px[~large].max()
    # a 3 mm bead at magnification ~1.64 is ~22 px across: the size estimate is within 15 %
    expected = 3.0 * 1000.0 / 600.0 / 0.2246
    assert np.all(np.abs(detections.diameters_px[~large] / expected - 1.0) < 0.15)
    assert np.all(detections.contrast > 1.0)


def test_nothing_in_an_open_field_with_noise():
    rng = np.random.default_rng(3)
    image = rng.normal(OPEN_FIELD_LEVEL, 600.0, (256, 256)).astype(np.uint16)
    image[100:140, 20:200] = 30000  # a bar, not a bead
    assert len(detect_beads(image)) == 0


@pytest.mark.parametrize(
    ("value", "problem"), [(40000, "blank"), (65535, "saturated"), (0, "saturated")]
)
def test_refuses_blank_and_saturated_images(value, problem):
    with pytest.raises(ValueError, match=problem):
        detect_beads(np.full((1024, 1024), value, dtype=np.uint16))


def test_refuses_wrong_dtype_and_shape():
    with pytest.raises(ValueError, match="dtype"):
        detect_beads(np.full((64, 64), 0.5, dtype=np.float64))
    with pytest.raises(ValueError, match="2-D"):
        detect_beads(np.full((64, 64, 3), 40000, dtype=np.uint16))
    with pytest.raises(ValueError, match="diameter"):
        detect_beads(
            np.full((64, 64), 40000, dtype=np.uint16), min_diameter_px=30, max_diameter_px=9
        )
