"""The twin's intensifier distortion: the rim displacements it promises, and its inverse."""

from __future__ import annotations

import numpy as np

from models.catalogue import load_part
from sim.xray.distortion import distort, undistort

CARM = load_part("carms", "generic_9in")


def test_rim_displacement_matches_the_catalogue():
    rim = (CARM.detector_width_mm / 2) / CARM.source_to_image_mm  # normalised rim radius
    moved = distort(CARM, np.array([[rim, 0.0]]))[0] * CARM.source_to_image_mm
    np.testing.assert_allclose(
        moved - [CARM.detector_width_mm / 2, 0.0],
        [CARM.pincushion_rim_mm, CARM.s_distortion_rim_mm],
        atol=1e-9,
    )


def test_undistort_inverts_distort_across_the_field():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.12, 0.12, size=(1000, 2))
    np.testing.assert_allclose(distort(CARM, undistort(CARM, xy)), xy, atol=1e-12)


def test_undistort_inverts_a_strong_s_distortion_and_the_centre():
    """Ten times the catalogue's distortion, both kinds, and the principal point itself."""
    from dataclasses import replace

    strong = replace(
        CARM,
        pincushion_rim_mm=10 * CARM.pincushion_rim_mm,
        s_distortion_rim_mm=10 * CARM.s_distortion_rim_mm + 5.0,
    )
    rng = np.random.default_rng(1)
    xy = np.vstack([[0.0, 0.0], rng.uniform(-0.12, 0.12, size=(1000, 2))])
    ideal = undistort(strong, xy)
    np.testing.assert_array_equal(ideal[0], [0.0, 0.0])
    np.testing.assert_allclose(distort(strong, ideal), xy, atol=1e-12)
