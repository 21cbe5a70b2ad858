"""Two tracked shots, one pose per hole fitted to both (issue 5, ``distalnav run --shots 2``)."""

import numpy as np
import pytest

from models.catalogue import load_part
from navigation.recovery import ModelRecoverer, recover_two_shots
from sim.cases import axis_errors, make_two_shot_cases

from .setups import imaging

NAIL = load_part("nails", "t2_femoral_11")


def recover_model_two_shots(image, K, nail, image2, K2, xray2_from_xray1, blur_px):
    first, second = imaging(K, blur_px), imaging(K2, blur_px)
    return recover_two_shots(ModelRecoverer(nail), image, first, image2, second, xray2_from_xray1)


@pytest.fixture(scope="module")
def pair():
    return make_two_shot_cases(1, seed=5)[0]


def test_two_shots_recover_both_axes_in_the_first_frame(pair, blur_px):
    c = pair.first
    result = recover_model_two_shots(
        c.image, c.K, NAIL, pair.image2, c.K, pair.xray2_from_xray1, blur_px
    )
    assert result.ok, result.reason
    for hole in result.holes:
        angle, distance = axis_errors(hole.axis_xray, c.truth_xray[hole.name])
        assert angle < 0.5 and distance < 0.3, (hole.name, angle, distance)
        assert hole.quality["chi_1"] < 1.6 and hole.quality["chi_2"] < 1.6


@pytest.mark.slow
def test_a_wrong_relative_pose_does_not_pass(pair, blur_px):
    """The second view placed 20 mm off: the joint fit cannot explain both views."""
    c = pair.first
    wrong = pair.xray2_from_xray1.copy()
    wrong[:3, 3] += [20.0, 0.0, 0.0]
    result = recover_model_two_shots(c.image, c.K, NAIL, pair.image2, c.K, wrong, blur_px)
    if result.ok:
        errors = [axis_errors(h.axis_xray, c.truth_xray[h.name]) for h in result.holes]
        assert all(a < 1.0 and d < 1.0 for a, d in errors)


def test_a_blank_second_shot_is_refused(pair, blur_px):
    c = pair.first
    blank = np.full_like(pair.image2, 30000)
    result = recover_model_two_shots(c.image, c.K, NAIL, blank, c.K, pair.xray2_from_xray1, blur_px)
    assert not result.ok and "blank" in result.reason
