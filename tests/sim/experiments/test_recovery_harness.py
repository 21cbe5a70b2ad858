"""The recovery harness: truth axes where the hole frames say, and scores that can fail."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from navigation.geometry import Axis
from navigation.recovery import HoleEstimate, Recovery
from sim.experiments.recovery import draw_deformation, make_cases, score_method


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


def test_deformations_follow_krettek_on_average():
    rng = np.random.default_rng(0)
    draws = [draw_deformation(rng) for _ in range(2000)]
    assert abs(np.mean([d.dorsal_mm for d in draws]) + 7.8) < 0.4  # 3 standard errors
    assert abs(np.std([d.lateral_mm for d in draws]) - 3.5) < 0.2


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


def test_adversarial_cases_cover_every_kind_with_truth_where_there_is_a_nail():
    from sim.experiments.recovery import ADVERSARIAL_KINDS, adversarial_cases

    cases = adversarial_cases(seed=1, per_kind=1)
    assert [c.kind for c in cases] == list(ADVERSARIAL_KINDS)
    for case in cases:
        has_truth = case.kind not in ("out_of_view", "blank", "saturated", "wrong_size")
        assert bool(case.truth_xray) == has_truth, case.kind
    assert next(c for c in cases if c.kind == "wrong_size").image.shape == (768, 768)
