"""The issue-5 sweeps (slow): >= 200 one-shot cases, the adversarial set, two-shot pairs.

``pytest -m slow tests/sim/experiments/test_recovery_sweeps.py -s`` prints the figures that
docs/results.md quotes.
"""

import json

import pytest

from sim.experiments.recovery import run_adversarial, run_recovery_sweep, run_two_shot_sweep


@pytest.mark.slow
def test_model_sweep_of_200_shots_has_no_false_positive():
    summary = run_recovery_sweep(200, seed=100, method="model")
    print("\n" + json.dumps(summary, indent=1))
    assert summary["false_positives"] == 0
    assert summary["refused"] <= 20  # a refusal costs a second shot: at most one in ten
    # issue 5's goals for one shot
    assert summary["angle_mean_deg"] <= 0.2
    assert summary["angle_p95_deg"] <= 0.5
    assert summary["position_mean_mm"] <= 0.1


@pytest.mark.slow
def test_adversarial_set_is_refused():
    summary = run_adversarial("model", seed=0, per_kind=6)
    print("\n" + json.dumps(summary, indent=1))
    assert summary["shots"] >= 50
    assert summary["false_positives"] == 0


@pytest.mark.slow
def test_two_shot_sweep():
    summary = run_two_shot_sweep(40, seed=200)
    print("\n" + json.dumps(summary, indent=1))
    assert summary["false_positives"] == 0
    assert summary["angle_mean_deg"] < 0.3
