"""Analytic cases of the drill clearance and the entry/exit measure."""

import numpy as np
import pytest

from navigation.geometry import Axis
from sim.procedure.scoring import drill_clearance_mm, offset_in_plane

HOLE = Axis([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])


def test_a_coaxial_bit_has_the_radial_clearance():
    assert drill_clearance_mm(HOLE, HOLE, 2.6, 2.1, 11.0) == pytest.approx(0.5, abs=1e-12)


def test_a_parallel_offset_bit_loses_its_offset():
    drill = Axis([0.3, 0.0, 5.0], [0.0, 0.0, -1.0])
    assert drill_clearance_mm(drill, HOLE, 2.6, 2.1, 11.0) == pytest.approx(0.2, abs=1e-12)


def test_a_tilted_bit_through_the_centre_loses_most_at_the_ends():
    tilt = np.radians(2.0)
    drill = Axis([0.0, 0.0, 0.0], [np.sin(tilt), 0.0, np.cos(tilt)])
    expected = 2.6 - (5.5 * np.tan(tilt) + 2.1 / np.cos(tilt))
    assert drill_clearance_mm(drill, HOLE, 2.6, 2.1, 11.0) == pytest.approx(expected, abs=1e-9)


def test_a_bit_too_far_off_cuts_the_nail():
    drill = Axis([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    assert drill_clearance_mm(drill, HOLE, 2.6, 2.1, 11.0) < 0


def test_offset_in_plane_is_the_distance_at_the_crossing():
    beam = Axis([0.2, 0.0, 0.0], [0.01, 0.0, 1.0])
    assert offset_in_plane(beam, HOLE, np.array([0.0, 0.0, 40.0])) == pytest.approx(0.6)
