"""Per-trial seeds and parameters: deterministic, paired across methods, stable as trials grow."""

from __future__ import annotations

import dataclasses

from sim.sweep.config import ERROR_SOURCES, load_sweep_config
from sim.sweep.trials import (
    ALL_OFF,
    ALL_ON,
    case_params,
    n_trials,
    plan,
    trial_seed,
    variants,
)

GRID = """
[grid]
"carm.angular_deg" = [0.0, 5.0]
"surgeon.pivot_gain" = [0.3, 0.5, 0.7]
[distributions]
"nail.deformation.lateral_mm" = { normal = [-4.5, 3.5] }
"nail.deformation.dorsal_mm" = { uniform = [-9.0, -6.0] }
"""


def test_seeds_are_deterministic_and_distinct():
    seeds = [trial_seed(7, case) for case in range(200)]
    assert seeds == [trial_seed(7, case) for case in range(200)]
    assert len(set(seeds)) == 200
    assert all(0 <= s < 2**63 for s in seeds)
    assert trial_seed(8, 0) != trial_seed(7, 0)


def test_parameters_cycle_the_grid_and_draw_reproducibly(make_config):
    config = load_sweep_config(make_config(trials=12, extra=GRID))
    params = [dict(case_params(config, c)) for c in range(12)]
    points = [(p["carm.angular_deg"], p["surgeon.pivot_gain"]) for p in params[:6]]
    assert points == [(0.0, 0.3), (0.0, 0.5), (0.0, 0.7), (5.0, 0.3), (5.0, 0.5), (5.0, 0.7)]
    assert [(p["carm.angular_deg"], p["surgeon.pivot_gain"]) for p in params[6:]] == points
    assert params == [dict(case_params(config, c)) for c in range(12)]
    lateral = [p["nail.deformation.lateral_mm"] for p in params]
    assert len(set(lateral)) == 12
    assert all(-9.0 <= p["nail.deformation.dorsal_mm"] <= -6.0 for p in params)


def test_clip_keeps_draws_in_range(make_config):
    extra = '[distributions]\n"surgeon.tip_error_mm" = { normal = [0.0, 1.0], clip = [0.0, 0.4] }\n'
    config = load_sweep_config(make_config(trials=50, extra=extra))
    draws = [dict(case_params(config, c))["surgeon.tip_error_mm"] for c in range(50)]
    assert min(draws) == 0.0 and max(draws) == 0.4
    for spec in plan(config):
        spec.scenario()  # every clipped draw is a valid scenario


def test_indices_cover_the_sweep_once_and_pair_methods(make_config):
    path = make_config(trials=5, extra=GRID)
    config = load_sweep_config(path).with_changes(methods=("oracle", "model"))
    specs = list(plan(config))
    assert [s.index for s in specs] == list(range(n_trials(config))) == list(range(10))
    for case in range(5):
        pair = [s for s in specs if s.case == case]
        assert [s.method for s in pair] == ["oracle", "model"]
        assert pair[0].seed == pair[1].seed and pair[0].params == pair[1].params
    # More trials: the first ones are the same trials, so a resume can extend a sweep.
    longer = list(plan(dataclasses.replace(config, trials=8)))
    assert longer[:10] == specs
    skipped = list(plan(config, frozenset({0, 1, 2, 7})))
    assert [s.index for s in skipped] == [3, 4, 5, 6, 8, 9]


def test_the_scenario_of_a_trial(make_config):
    config = load_sweep_config(make_config(trials=3, extra=GRID))
    spec = next(iter(plan(config)))
    scenario = spec.scenario()
    assert scenario.carm.angular_deg == 0.0 and scenario.surgeon.pivot_gain == 0.3
    assert scenario.nail.deformation.lateral_mm == dict(spec.params)["nail.deformation.lateral_mm"]
    assert not scenario.errors.calibration  # the config's fixed override
    assert scenario.seed == config.base.seed  # the set-up seed stays; the trial's is spec.seed


def test_error_budget_variants_switch_one_source_on(make_config):
    extra = "[error_budget]\nenabled = true\n"
    config = load_sweep_config(make_config(trials=2, extra=extra))
    kinds = variants(config)
    assert kinds[0] == ALL_OFF and kinds[-1] == ALL_ON and len(kinds) == len(ERROR_SOURCES) + 2
    specs = list(plan(config))
    assert len(specs) == 2 * len(kinds)
    for spec in specs:
        errors = spec.scenario().errors
        on = [s for s in ERROR_SOURCES if getattr(errors, s)]
        if spec.variant == ALL_OFF:
            assert on == []
        elif spec.variant == ALL_ON:
            assert on == list(ERROR_SOURCES)
        else:
            assert on == [spec.variant.removeprefix("only_")]
    assert len({s.seed for s in specs if s.case == 0}) == 1
