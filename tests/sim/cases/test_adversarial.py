"""The adversarial set: every kind, with truth where there is a nail to see."""

from __future__ import annotations

from sim.cases import ADVERSARIAL_KINDS, adversarial_cases


def test_adversarial_cases_cover_every_kind_with_truth_where_there_is_a_nail():
    """(What the recovery methods make of them: ``distalnav experiment adversarial``'s test.)"""
    cases = adversarial_cases(seed=2, per_kind=1)
    assert [c.kind for c in cases] == list(ADVERSARIAL_KINDS)
    for case in cases:
        has_truth = case.kind not in ("out_of_view", "blank", "saturated", "wrong_size")
        assert bool(case.truth_xray) == has_truth, case.kind
    assert next(c for c in cases if c.kind == "wrong_size").image.shape == (768, 768)
