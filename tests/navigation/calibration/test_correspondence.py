"""Plate bead identification on rendered shots: tilts, the back of the plate, occlusion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.carm import XrayExposure
from models.materials import load_attenuation_table
from models.scenario import load_scenario
from navigation.calibration.beads import BeadDetections, detect_beads
from navigation.calibration.correspondence import match_plate
from sim.procedure.carm_calibration import calibration_data, render_plate_shot
from sim.scene import build_scene
from sim.xray.render import XrayRenderer

# Columns: plate x, y, z in world at rest (sim/scene/tools.py: x = world x, z = world +y).
REST = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
IDENTITY_TOLERANCE_PX = 15.0  # distortion moves beads a few px; the pitch is ~140 px

# name: (world tilt about x, y in deg, rotation in the plate frame, plate centre in world mm)
VIEWS = {
    "tilted": ([20.0, -15.0], Rotation.identity(), [30.0, 20.0, 905.0]),
    "back": ([-15.0, 20.0], Rotation.from_euler("x", 180.0, degrees=True), [30.0, 0.0, 905.0]),
    "in_plane_90": ([10.0, 25.0], Rotation.from_euler("z", 93.0, degrees=True), [25.0, 0.0, 910.0]),
}


@pytest.fixture(scope="module")
def shots():
    """Per view: (image, plate-frame to pixel points via the true (distorted) chain, plate)."""
    scene = build_scene(load_scenario())
    renderer = XrayRenderer(scene.parts.carm, load_attenuation_table(), distortion=True)
    plate = scene.parts.plate
    out = {}
    for seed, (name, (tilt, local, centre)) in enumerate(VIEWS.items()):
        world_from_plate = np.eye(4)
        world = Rotation.from_euler("xy", tilt, degrees=True).as_matrix() @ REST
        world_from_plate[:3, :3] = world @ local.as_matrix()
        world_from_plate[:3, 3] = centre
        image, xray_from_plate = render_plate_shot(
            scene,
            calibration_data(scene),
            renderer,
            world_from_plate,
            XrayExposure(),
            np.random.default_rng(seed),
        )
        out[name] = (image, _projector(xray_from_plate, scene.parts.carm.intrinsics()), plate)
    return out


def _projector(xray_from_plate, intrinsics):
    def project(points_plate: np.ndarray) -> np.ndarray:
        xyz = np.column_stack([points_plate[:, :2], np.zeros(len(points_plate))])
        uvw = (xyz @ xray_from_plate[:3, :3].T + xray_from_plate[:3, 3]) @ intrinsics.T
        return uvw[:, :2] / uvw[:, 2:3]

    return project


def _check_identities(match, project, plate) -> None:
    """Each matched detection lies at the (ideal) projection of the bead it is labelled as."""
    truth = project(plate.bead_centres_mm())
    distance = np.linalg.norm(match.centres_px[:, None] - truth[None], axis=2)
    assert np.array_equal(distance.argmin(axis=1), match.bead_index)
    assert distance.min(axis=1).max() < IDENTITY_TOLERANCE_PX


@pytest.mark.parametrize("view", list(VIEWS))
def test_identifies_every_bead(shots, view):
    image, project, plate = shots[view]
    match = match_plate(detect_beads(image), plate)
    assert len(match.bead_index) == 25
    _check_identities(match, project, plate)
    assert match.residual_px < 3.0
    predicted = cv2.perspectiveTransform(plate.bead_centres_mm()[None, :, :2], match.homography)
    assert np.abs(predicted[0] - match.centres_px).max() < 4.0


def test_back_view_is_mirrored(shots):
    _, _, plate = shots["back"]
    front = match_plate(detect_beads(shots["tilted"][0]), plate).homography
    back = match_plate(detect_beads(shots["back"][0]), plate).homography
    # the orientation of the plate's x-y axes in the image flips when seen from the back
    assert np.sign(np.linalg.det(front[:2, :2] / front[2, 2])) != np.sign(
        np.linalg.det(back[:2, :2] / back[2, 2])
    )


def test_forty_percent_covered(shots):
    image, project, plate = shots["tilted"]
    # rows 2 and 3 (10 of 25 beads, no large one) under a black rectangle on the plate
    corners = project(np.array([[-60.0, -10.0], [60.0, -10.0], [60.0, 30.0], [-60.0, 30.0]]))
    covered = image.copy()
    cv2.fillPoly(covered, [np.round(corners).astype(np.int32)], 0)
    match = match_plate(detect_beads(covered), plate)
    rows = match.bead_index // plate.cols
    assert len(match.bead_index) == 15
    assert not np.isin(rows, [2, 3]).any()
    _check_identities(match, project, plate)


def test_three_large_beads_still_match(shots):
    image, project, plate = shots["in_plane_90"]
    detections = detect_beads(image)
    far = project(plate.bead_centres_mm()[[4 * plate.cols + 3]])
    keep = np.linalg.norm(detections.centres_px - far, axis=1) > 30.0  # drop the far bead (4, 3)
    subset = BeadDetections(
        detections.centres_px[keep], detections.diameters_px[keep], detections.contrast[keep]
    )
    match = match_plate(subset, plate)
    assert len(match.bead_index) == 24
    assert 4 * plate.cols + 3 not in match.bead_index
    _check_identities(match, project, plate)


def test_a_stray_large_blob_in_place_of_a_hidden_large_bead_is_refused(shots):
    """Five large detections that no assignment of the plate's five fits (one is a blob off the
    plate): refused with the reason, never labelled."""
    image, project, plate = shots["in_plane_90"]
    detections = detect_beads(image)
    hidden = int(np.flatnonzero(plate.bead_diameters_mm() > plate.bead_diameter_mm)[-1])
    at = project(plate.bead_centres_mm()[[hidden]])
    keep = np.linalg.norm(detections.centres_px - at, axis=1) > 30.0
    assert np.count_nonzero(~keep) == 1
    big = int(np.argmax(detections.diameters_px))
    stray = detections.centres_px[keep].min(axis=0) - 150.0  # beyond the plate's corner
    with_stray = BeadDetections(
        np.vstack([detections.centres_px[keep], stray]),
        np.append(detections.diameters_px[keep], detections.diameters_px[big]),
        np.append(detections.contrast[keep], detections.contrast[big]),
    )
    with pytest.raises(
        ValueError, match=r"no assignment of the large beads|only \d+ beads matched"
    ):
        match_plate(with_stray, plate)


def test_too_few_beads_refuses(shots):
    image, project, plate = shots["tilted"]
    # crop to a corner: beads (0, 0), (0, 1), (0, 2), (1, 0) and (1, 1)
    corner = project(plate.bead_centres_mm()[[0, 1, 2, 5, 6]])
    lo = np.floor(corner.min(axis=0) - 50).astype(int)
    hi = np.ceil(corner.max(axis=0) + 50).astype(int)
    crop = np.ascontiguousarray(image[lo[1] : hi[1], lo[0] : hi[0]])
    detections = detect_beads(crop)
    assert len(detections) == 5
    with pytest.raises(ValueError, match=r"only \d+ beads matched|found \d+ large beads"):
        match_plate(detections, plate)


def test_too_few_large_beads_refuses(shots):
    image, _, plate = shots["tilted"]
    detections = detect_beads(image)
    small = detections.diameters_px < np.median(detections.diameters_px) * 1.2
    only_small = BeadDetections(
        detections.centres_px[small], detections.diameters_px[small], detections.contrast[small]
    )
    with pytest.raises(ValueError, match="large beads"):
        match_plate(only_small, plate)
