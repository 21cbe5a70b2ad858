"""Nail deformation: nominal frames without it, the analytic arc with it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.catalogue import load_part
from models.nail import NailDeformation, centreline_frame, hole_frames, nominal_hole_frames

NAIL = load_part("nails", "t2_femoral_11")
TOL_MM = 1e-6
TOL_RAD = 1e-6


def _angle(u, v) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def test_zero_deformation_gives_the_nominal_hole_frames():
    for hole in NAIL.holes:
        frame = hole_frames(NAIL, NailDeformation())[hole.name]
        np.testing.assert_allclose(frame[:3, 3], [0.0, 0.0, hole.distance_from_tip_mm], atol=1e-12)
        np.testing.assert_allclose(frame[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # axis along nail x
        np.testing.assert_allclose(frame[:3, 0], [0.0, 0.0, 1.0], atol=1e-12)
        assert np.linalg.det(frame[:3, :3]) == pytest.approx(1.0)


def _arc_radius_from_tip(deformation: NailDeformation) -> tuple[float, np.ndarray, np.ndarray]:
    """Radius of the circle tangent to -z at the bend origin through the deformed tip."""
    origin = np.array([0.0, 0.0, deformation.bend_length_mm])
    d = centreline_frame(deformation, 0.0)[:3, 3] - origin
    n = np.array([deformation.lateral_mm, deformation.dorsal_mm, 0.0]) / deformation.deflection_mm
    return float(d @ d / (2.0 * n @ d)), origin, n


@pytest.mark.parametrize(
    ("lateral", "dorsal", "length"), [(-4.5, -7.8, 200.0), (6.0, 0.0, 150.0), (0.0, 12.0, 300.0)]
)
def test_known_bend_matches_the_analytic_arc(lateral, dorsal, length):
    deformation = NailDeformation(lateral_mm=lateral, dorsal_mm=dorsal, bend_length_mm=length)
    tip = centreline_frame(deformation, 0.0)[:3, 3]
    np.testing.assert_allclose(tip[:2], [lateral, dorsal], atol=TOL_MM)
    radius, origin, n = _arc_radius_from_tip(deformation)
    down = np.array([0.0, 0.0, -1.0])
    frames = hole_frames(NAIL, deformation)
    nominal = nominal_hole_frames(NAIL)
    for hole in NAIL.holes:
        phi = (length - hole.distance_from_tip_mm) / radius  # arc length over radius
        expected = origin + radius * np.sin(phi) * down + radius * (1 - np.cos(phi)) * n
        frame = frames[hole.name]
        np.testing.assert_allclose(frame[:3, 3], expected, atol=TOL_MM)
        displacement = frame[:3, 3] - nominal[hole.name][:3, 3]
        assert np.linalg.norm(displacement) == pytest.approx(
            np.linalg.norm(expected - nominal[hole.name][:3, 3]), abs=TOL_MM
        )
        # the nail's tangent (hole x) tilts by phi in the bending plane; the hole axis tilts with it
        assert _angle(frame[:3, 0], [0.0, 0.0, 1.0]) == pytest.approx(phi, abs=TOL_RAD)
        bend_axis = np.cross(down, n)
        expected_axis = _rotate(nominal[hole.name][:3, 2], bend_axis, phi)
        assert _angle(frame[:3, 2], expected_axis) == pytest.approx(0.0, abs=TOL_RAD)


def _rotate(v, axis, angle):
    axis = axis / np.linalg.norm(axis)
    return (
        v * np.cos(angle)
        + np.cross(axis, v) * np.sin(angle)
        + axis * (axis @ v) * (1 - np.cos(angle))
    )


def test_pure_torsion_turns_holes_about_the_nail_axis_in_proportion():
    deformation = NailDeformation(torsion_deg=2.0, bend_length_mm=200.0)
    for hole in NAIL.holes:
        frame = hole_frames(NAIL, deformation)[hole.name]
        np.testing.assert_allclose(frame[:3, 3], [0, 0, hole.distance_from_tip_mm], atol=TOL_MM)
        expected = np.radians(2.0) * (200.0 - hole.distance_from_tip_mm) / 200.0
        axis = frame[:3, 2]
        assert np.arctan2(axis[1], axis[0]) == pytest.approx(expected, abs=TOL_RAD)


def test_stations_proximal_of_the_bend_are_untouched():
    deformation = NailDeformation(lateral_mm=5.0, dorsal_mm=-3.0, torsion_deg=1.0)
    expected = np.eye(4)
    expected[2, 3] = 250.0
    np.testing.assert_allclose(centreline_frame(deformation, 250.0), expected, atol=1e-12)


@settings(max_examples=30, deadline=None, derandomize=True, database=None)
@given(
    lateral=st.floats(-20.0, 20.0),
    dorsal=st.floats(-20.0, 20.0),
    torsion=st.floats(-5.0, 5.0),
    length=st.floats(60.0, 400.0),
)
def test_deformed_centre_line_keeps_arc_length_and_stays_rigid(lateral, dorsal, torsion, length):
    deformation = NailDeformation(
        lateral_mm=lateral, dorsal_mm=dorsal, torsion_deg=torsion, bend_length_mm=length
    )
    # 200 chords: the polyline falls short of the arc by at most 1.1e-6 of its length over
    # these draws (a 20 mm lateral and dorsal bend over 60 mm), well inside the tolerance
    s = np.linspace(0.0, length, 201)
    points = np.array([centreline_frame(deformation, si)[:3, 3] for si in s])
    arc = np.linalg.norm(np.diff(points, axis=0), axis=1).sum()
    assert arc == pytest.approx(length, rel=1e-5)  # chord sum of a fine polyline
    frame = centreline_frame(deformation, length / 3)
    np.testing.assert_allclose(frame[:3, :3] @ frame[:3, :3].T, np.eye(3), atol=1e-12)
    tip = centreline_frame(deformation, 0.0)[:3, 3]
    np.testing.assert_allclose(tip[:2], [lateral, dorsal], atol=TOL_MM)


def test_impossible_deflection_is_refused():
    with pytest.raises(ValueError, match="tip deflection exceeds"):
        NailDeformation(lateral_mm=30.0, dorsal_mm=0.0, bend_length_mm=40.0)
