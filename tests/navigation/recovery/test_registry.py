"""Every method is built by name from the registry with the settings a scenario file gives."""

from __future__ import annotations

import numpy as np
import pytest

from models.catalogue import load_part
from models.config import ConfigError
from models.scenario import load_scenario
from navigation.recovery import (
    METHODS,
    ImagingSetup,
    Recoverer,
    ToolCurve,
    make_recoverer,
    needs_tool_curve,
)

NAIL = load_part("nails", "t2_femoral_11")
CURVE = ToolCurve((1200.0, -30.0, -0.2), 0.0, 20.0)

SCENARIO = """
name = "tuned"
[recovery.shot]
blank_contrast = 0.08
[recovery.model]
max_chi = 1.9
fit_threads = 1
depth_scan = [0.9, 1.05, 4]
[recovery.model.fit]
max_iterations = 25
[recovery.model.detection]
min_band_votes = 80
[recovery.frontoparallel]
min_axis_ratio = 0.85
[recovery.frontoparallel.detection]
edge_sigma_px = 2.0
[recovery.toolcurve]
min_fill = 0.7
refuse_ambiguous = false
"""


@pytest.fixture()
def settings(tmp_path):
    path = tmp_path / "tuned.toml"
    path.write_text(SCENARIO)
    return load_scenario(path).recovery


def test_every_method_is_built_from_the_registry_with_the_file_s_settings(settings):
    built = {m: make_recoverer(m, NAIL, settings, tool_curve=CURVE) for m in METHODS}
    assert set(built) == {"model", "frontoparallel", "toolcurve"}
    for method, recoverer in built.items():
        assert isinstance(recoverer, Recoverer) and recoverer.method == method
        assert recoverer.checks.blank_contrast == 0.08
        assert recoverer.nail is NAIL
    model = built["model"].settings
    assert (model.max_chi, model.fit_threads, model.depth_scan) == (1.9, 1, (0.9, 1.05, 4))
    assert model.fit.max_iterations == 25 and model.detection.min_band_votes == 80
    frontoparallel = built["frontoparallel"].settings
    assert frontoparallel.min_axis_ratio == 0.85
    assert frontoparallel.detection.edge_sigma_px == 2.0
    assert frontoparallel.detection.min_band_votes == 60  # each method its own detection
    toolcurve = built["toolcurve"]
    assert toolcurve.settings.min_fill == 0.7 and not toolcurve.settings.refuse_ambiguous
    assert toolcurve.tool_curve is CURVE


def test_the_settings_change_what_a_method_does(settings):
    """The blank check of the file's settings refuses a faint shot the defaults pass."""
    image = np.full((64, 64), 30000, np.uint16)
    image[20:40, 10:50] = 28500  # 5 % contrast
    imaging = ImagingSetup.uncalibrated_pose(np.eye(3), (64, 64), 1.0)
    tuned = make_recoverer("frontoparallel", NAIL, settings).recover(image, imaging)
    default = make_recoverer("frontoparallel", NAIL).recover(image, imaging)
    assert not tuned.ok and "blank" in tuned.reason
    assert not default.ok and "blank" not in default.reason


def test_unknown_methods_keys_and_missing_state_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match=r"unknown recovery method 'hough'.*model"):
        make_recoverer("hough", NAIL)
    assert needs_tool_curve("toolcurve") and not needs_tool_curve("model")
    with pytest.raises(ValueError, match="tool-curve database"):
        make_recoverer("toolcurve", NAIL)
    path = tmp_path / "bad.toml"
    path.write_text("[recovery.model]\nmax_chii = 2.0\n")
    with pytest.raises(ConfigError, match=r"recovery\.model\.max_chii: unknown key"):
        load_scenario(path)
    path.write_text("[recovery.model]\ndepth_scan = [1.1, 0.9, 3]\n")
    with pytest.raises(ConfigError, match=r"recovery\.model: depth_scan"):
        load_scenario(path)
