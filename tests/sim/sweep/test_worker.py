"""The worker's trial: the spec's views reach the trial."""

from __future__ import annotations

import dataclasses

from sim.sweep.config import load_sweep_config
from sim.sweep.trials import plan
from sim.sweep.worker import run_spec


def test_a_spec_s_two_shots_reach_the_trial(make_config):
    # a config refuses this pair; a spec made by hand shows the trial was asked for two views
    spec = next(plan(load_sweep_config(make_config(trials=1))))
    row = run_spec(dataclasses.replace(spec, shots=2))
    assert "'oracle' has no two-shot mode" in row["error"]
