"""Scenario files: the catalogue of scenes loads, bad keys are named, the docs match the code."""

from __future__ import annotations

from pathlib import Path

import pytest

from models.config import ConfigError
from models.scenario import SCENES_DIR, load_scenario, parts, scenario_keys_markdown

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted(SCENES_DIR.glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_catalogued_scene_loads(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    assert parts(scenario).nail.name == scenario.nail.design


def test_default_scene_has_the_documented_deformation():
    scenario = load_scenario()
    assert scenario.nail.deformation.lateral_mm == -4.5
    assert scenario.nail.deformation.dorsal_mm == -7.8


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[carm]\nangulr_deg = 3.0\n", "carm.angulr_deg: unknown key"),
        ("[carm]\nangular_deg = 60.0\n", "carm.angular_deg = 60.0 deg: out of range [-45, 45]"),
        ("[nail.deformation]\ntorsion_deg = 20\n", "nail.deformation.torsion_deg = 20.0 deg"),
        ('[nail]\ndesign = "gamma3"\n', "nail.design = 'gamma3': no nails entry 'gamma3'"),
        ('[leg]\nbone_marker = "L"\n', "marker patterns must differ"),
        ("[robot]\ninitial_joints = [0.0, 0.0, 45.0, 0.0]\n", "robot.initial_joints[2] = 45"),
        ("colour = 1\n", "colour: unknown key"),
        ("[carm\n", "not valid TOML"),
    ],
)
def test_bad_scenarios_fail_naming_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, text))
    assert message in str(err.value)


def test_overrides_replace_top_level_keys():
    assert load_scenario(seed=7).seed == 7
    with pytest.raises(ConfigError, match="seed = -1"):
        load_scenario(seed=-1)


def test_docs_scenario_reference_is_generated_from_the_code():
    doc = (ROOT / "docs" / "scenario.md").read_text()
    assert scenario_keys_markdown() in doc, "regenerate docs/scenario.md: python -m models.scenario"


def test_a_scenario_path_that_is_a_directory_is_refused_by_name(tmp_path):
    with pytest.raises(ConfigError, match="is a directory"):
        load_scenario(tmp_path)
