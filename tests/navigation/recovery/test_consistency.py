"""The checks that fitted holes are one nail of the design."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.catalogue import load_part
from models.recovery_settings import ModelSettings
from navigation.geometry import Axis
from navigation.recovery.consistency import nail_consistency
from navigation.recovery.result import HoleEstimate

NAIL = load_part("nails", "t2_femoral_11")


def _holes(spread_deg: float) -> list[HoleEstimate]:
    """The design's two holes 30 mm apart along x, the second's axis turned by ``spread_deg``."""
    z = np.array([0.0, 0.0, 1.0])
    turned = Rotation.from_rotvec([np.radians(spread_deg), 0.0, 0.0]).apply(z)
    return [
        HoleEstimate("distal_1", Axis(np.array([0.0, 0.0, 600.0]), z)),
        HoleEstimate("distal_2", Axis(np.array([30.0, 0.0, 600.0]), turned)),
    ]


@pytest.mark.parametrize(("spread_deg", "refused"), [(0.8, False), (1.5, True)])
def test_holes_whose_axes_disagree_past_the_bend_are_refused(spread_deg, refused):
    x = np.array([1.0, 0.0, 0.0])
    quality, reason = nail_consistency(NAIL, _holes(spread_deg), [x, x], 1.0)
    assert quality["hole_axis_spread_deg"] == pytest.approx(spread_deg)
    assert quality["hole_spacing_error_mm"] == pytest.approx(0.0, abs=1e-9)
    assert (reason is not None) == refused
    if refused:
        assert "disagree by 1.5 deg > 1.1" in reason


def test_the_two_view_fit_has_its_own_bound():
    x = np.array([1.0, 0.0, 0.0])
    loose = ModelSettings(two_shot_max_hole_axis_spread_deg=2.0)
    bound = loose.two_shot_max_hole_axis_spread_deg
    _, reason = nail_consistency(NAIL, _holes(1.5), [x, x], 1.0, loose, bound)
    assert reason is None
    _, reason = nail_consistency(NAIL, _holes(2.5), [x, x], 1.0, loose, bound)
    assert "> 2.0" in reason
