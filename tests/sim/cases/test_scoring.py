"""Scores against the truth: the truth scores perfectly, a wrong answer is a false positive."""

from __future__ import annotations

from navigation.geometry import Axis
from navigation.recovery import HoleEstimate, Recovery
from sim.cases import make_cases, score_method


def test_the_truth_scores_perfectly_and_a_tilted_guess_is_a_false_positive():
    cases = make_cases(2, seed=4)

    def truth(case):
        holes = tuple(HoleEstimate(n, a) for n, a in case.truth_xray.items())
        return Recovery(method="truth", status="ok", holes=holes)

    def tilted(case):
        holes = []
        for name, axis in case.truth_xray.items():
            holes.append(HoleEstimate(name, Axis(axis.point_mm, axis.direction + [0.05, 0, 0])))
        return Recovery(method="tilted", status="ok", holes=tuple(holes))

    perfect = score_method(truth, cases)
    assert perfect.summary()["angle_mean_deg"] < 1e-9 and perfect.false_positives() == 0
    assert score_method(tilted, cases).false_positives() == 4  # ~2.9 deg off, every hole
    refusing = score_method(lambda c: Recovery.refused("none", "not today"), cases)
    assert refusing.refused == 2 and refusing.reasons == ("not today", "not today")
