"""One-shot recovery cases: seeded shots whose truth is two hole axes near the isocentre."""

from __future__ import annotations

import numpy as np

from sim.cases import make_cases


def test_cases_are_seeded_and_their_truth_is_two_hole_axes_near_the_isocentre():
    first, again = make_cases(2, seed=3), make_cases(2, seed=3)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.image, b.image)
    for case in first:
        assert set(case.truth_xray) == {"distal_1", "distal_2"}
        for axis in case.truth_xray.values():
            assert 590.0 < axis.point_mm[2] < 650.0  # about the source-to-isocentre distance
            assert abs(axis.direction[2]) > np.cos(np.radians(20.0))  # within 20 deg of the beam
        assert abs(case.angular_deg) <= 10.0 and abs(case.orbital_deg) <= 10.0
