"""Sweep configs: parsing, dotted overrides, and errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from models.config import ConfigError
from models.scenario import load_scenario
from sim.sweep.config import ERROR_SOURCES, load_sweep_config
from sim.sweep.overrides import apply_overrides, leaf_hint
from sim.sweep.trials import plan

CONFIGS = Path(__file__).parents[3] / "sim" / "experiments"


def _load(tmp_path: Path, text: str):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return load_sweep_config(path)


def test_a_full_config_parses(tmp_path):
    config = _load(
        tmp_path,
        """
name = "full"
methods = ["model", "oracle"]
trials = 6
seed = 3
[overrides]
"errors.surgeon" = false
[grid]
"carm.angular_deg" = [0, 5.0]
"tracker.pose_noise_model" = ["polaris_vega"]
[distributions]
"nail.deformation.lateral_mm" = { normal = [-4.5, 3.5], clip = [-12, 3] }
"surgeon.tip_error_mm" = { uniform = [0.0, 0.3] }
[error_budget]
enabled = true
rank_by = "angular_error_deg"
""",
    )
    assert config.methods == ("model", "oracle")
    assert config.trials == 6 and config.seed == 3
    assert not config.base.errors.surgeon
    assert config.grid[0].key == "carm.angular_deg"
    assert config.grid[0].values == (0.0, 5.0)  # converted as the scenario loader converts
    assert config.distributions[0].clip == (-12.0, 3.0)
    assert config.distributions[1].kind == "uniform"
    assert config.error_budget.enabled and config.error_budget.sources == ERROR_SOURCES
    assert config.swept_keys[-1] == "surgeon.tip_error_mm"


def test_the_shipped_configs_parse():
    paths = sorted(CONFIGS.glob("*.toml"))
    assert len(paths) >= 8
    for path in paths:
        config = load_sweep_config(path)
        assert config.name == path.stem
    assert load_sweep_config(CONFIGS / "error_budget.toml").error_budget.enabled
    assert load_sweep_config(CONFIGS / "smoke.toml").trials == 20


def test_error_budget_true_is_a_shorthand(tmp_path):
    config = _load(tmp_path, 'name = "b"\nerror_budget = true\n')
    assert config.error_budget.enabled and config.error_budget.rank_by == "exit_error_mm"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('name = "x"\ntrails = 3\n', ["trails", "unknown key"]),
        ("trials = 3\n", ["name", "required"]),
        ('name = "x"\ntrials = 0\n', ["trials", "out of range"]),
        ('name = "x"\nmethods = ["magic"]\n', ["methods", "magic"]),
        ('name = "x"\nscenario = "nowhere"\n', ["scenario", "nowhere", "default"]),
        ('name = "x"\nscenario = "missing.toml"\n', ["missing.toml", "no such file"]),
        ('name = "x"\n[grid]\n"carm.angualr_deg" = [1.0]\n', ["carm.angualr_deg", "angular_deg"]),
        ('name = "x"\n[grid]\n"carm.angular_deg" = [1.0, 50.0]\n', ["grid[1]", "carm.angular_deg"]),
        ('name = "x"\n[grid]\n"carm.angular_deg" = 1.0\n', ["grid.carm.angular_deg", "array"]),
        ('name = "x"\n[grid]\n"carm.angular_deg" = [1.0, 1]\n', ["carm.angular_deg", "repeat"]),
        ('name = "x"\n[grid]\n"tracker.camera" = ["nope"]\n', ["tracker.camera", "nope"]),
        ('name = "x"\n[grid]\n"carm.angular_deg.x" = [1.0]\n', ["carm.angular_deg", "value"]),
        (
            'name = "x"\n[distributions]\n"carm.angular_deg" = { gauss = [0, 1] }\n',
            ["distributions.carm.angular_deg.gauss", "unknown"],
        ),
        (
            'name = "x"\n[distributions]\n"carm.angular_deg" = { normal = [0, -1] }\n',
            ["carm.angular_deg", "negative"],
        ),
        (
            'name = "x"\n[distributions]\n"carm.angular_deg" = { uniform = [2, 1] }\n',
            ["carm.angular_deg", "above"],
        ),
        (
            'name = "x"\n[distributions]\n"carm.angular_deg" = { normal = [90, 1] }\n',
            ["carm.angular_deg", "out of range"],
        ),
        (
            'name = "x"\n[distributions]\n"tracker.camera" = { normal = [0, 1] }\n',
            ["tracker.camera", "number"],
        ),
        (
            'name = "x"\n[distributions]\n"no.such" = { normal = [0, 1] }\n',
            ["distributions", "no.such"],
        ),
        (
            'name = "x"\n[overrides]\n"seed" = 1\n[grid]\n"seed" = [1, 2]\n',
            ["seed", "[overrides]", "[grid]"],
        ),
        (
            'name = "x"\nerror_budget = true\n[grid]\n"errors.tracking" = [true, false]\n',
            ["errors.tracking", "error budget"],
        ),
        ('name = "x"\n[error_budget]\nrank_by = "speed"\n', ["error_budget.rank_by", "speed"]),
        ('name = "x"\nshots = 3\n', ["shots", "out of range"]),
        ('name = "x"\nshots = 2\nmethods = ["model", "oracle"]\n', ["oracle", "two-shot"]),
    ],
)
def test_errors_name_the_key(tmp_path, text, words):
    with pytest.raises(ConfigError) as info:
        _load(tmp_path, text)
    message = str(info.value)
    assert str(tmp_path / "sweep.toml") in message
    for word in words:
        assert word in message, message


def test_not_toml_and_no_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_sweep_config(tmp_path / "none.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        _load(tmp_path, "name = \n")


def test_overrides_set_nested_keys_and_check_them():
    base = load_scenario()
    changed = apply_overrides(
        base,
        {"nail.deformation.lateral_mm": -2, "errors.tracking": False, "seed": 5},
    )
    assert changed.nail.deformation.lateral_mm == -2.0
    assert isinstance(changed.nail.deformation.lateral_mm, float)
    assert changed.nail.deformation.dorsal_mm == base.nail.deformation.dorsal_mm
    assert not changed.errors.tracking and changed.seed == 5
    assert base.errors.tracking  # frozen: the base is untouched
    whole = apply_overrides(base, {"errors": {"tracking": False}})
    assert whole.errors.calibration and not whole.errors.tracking
    with pytest.raises(ConfigError, match=r"errors.trackng: unknown key 'trackng' in errors"):
        apply_overrides(base, {"errors.trackng": False})
    with pytest.raises(ConfigError, match=r"errors\.tracking: expected true or false"):
        apply_overrides(base, {"errors.tracking": 1})
    # a cross-field check of the section runs on the case's real values
    short = apply_overrides(base, {"nail.deformation.bend_length_mm": 20.0})
    with pytest.raises(ConfigError, match=r"nail.deformation.lateral_mm = -12.0: tip deflection"):
        apply_overrides(short, {"nail.deformation.lateral_mm": -12.0})
    assert leaf_hint("carm.angular_deg") is float
    with pytest.raises(ConfigError, match="unknown key 'nope'"):
        leaf_hint("nope")


def test_a_grid_varies_a_recovery_setting_checked_like_any_key():
    base = load_scenario()
    tuned = apply_overrides(
        base, {"recovery.model.max_chi": 2.0, "recovery.model.fit.max_iterations": 20}
    )
    assert tuned.recovery.model.max_chi == 2.0 and tuned.recovery.model.fit.max_iterations == 20
    assert tuned.recovery.frontoparallel == base.recovery.frontoparallel
    with pytest.raises(ConfigError, match=r"recovery\.model\.max_chi = 0\.5: out of range"):
        apply_overrides(base, {"recovery.model.max_chi": 0.5})
    with pytest.raises(ConfigError, match=r"recovery\.model\.depth_scan = .*needs 0 < lo <= hi"):
        apply_overrides(base, {"recovery.model.depth_scan": [1.1, 0.9, 3]})


def test_a_two_shot_sweep_plans_two_shot_trials_and_keeps_one_shot_fingerprints(tmp_path):
    one = _load(tmp_path, 'name = "x"\nscenario = "default"\n')
    also_one = _load(tmp_path, 'name = "x"\nscenario = "default"\nshots = 1\n')
    two = _load(tmp_path, 'name = "x"\nscenario = "default"\nshots = 2\n')
    assert (one.shots, two.shots) == (1, 2)
    assert one.fingerprint() == also_one.fingerprint() != two.fingerprint()
    assert {spec.shots for spec in plan(two)} == {2} and {s.shots for s in plan(one)} == {1}
    with pytest.raises(ConfigError, match="two-shot"):
        two.with_changes(methods=("frontoparallel",))
