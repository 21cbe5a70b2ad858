"""Calibration and registration files read back: every bad field refused by name."""

from __future__ import annotations

import json

import numpy as np
import pytest

from models.config import ConfigError
from sim.procedure.setup_files import load_imaging, load_registration

GOOD = {
    "K": [[4000.0, 0.0, 512.0], [0.0, 4000.0, 512.0], [0.0, 0.0, 1.0]],
    "image_size_px": [1024, 1024],
    "distortion": {"k1": 0.01, "k2": 0.0, "s1": 0.0, "s2": 0.0, "p1": 0.0, "p2": 0.0},
    "carm_marker_from_xray": np.eye(4).tolist(),
    "blur_sigma_px": 0.9,
}


def _write(tmp_path, data):
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(data))
    return path


def test_a_calibration_file_reads_back_as_the_imaging_set_up(tmp_path):
    imaging = load_imaging(_write(tmp_path, GOOD))
    np.testing.assert_array_equal(imaging.K, GOOD["K"])
    assert imaging.size_px == (1024, 1024) and imaging.blur_sigma_px == 0.9
    assert imaging.distortion.k1 == 0.01


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"K": [[1.0, 2.0]]}, "'K' must be (3, 3)"),
        ({"image_size_px": None}, "'image_size_px' must be (2,)"),
        ({"image_size_px": "wide"}, "'image_size_px' is not numbers"),
        ({"distortion": {"q9": 1.0}}, "'distortion'"),
        ({"blur_sigma_px": 0.0}, "'blur_sigma_px' must be a positive number"),
        ({"carm_marker_from_xray": (2 * np.eye(4)).tolist()}, "carm_marker_from_xray"),
    ],
)
def test_a_bad_field_is_refused_by_name(tmp_path, change, named):
    with pytest.raises(ConfigError, match=named.replace("(", r"\(").replace(")", r"\)")):
        load_imaging(_write(tmp_path, {**GOOD, **change}))


def test_a_missing_field_or_file_is_refused_by_name(tmp_path):
    with pytest.raises(ConfigError, match="no 'K'"):
        load_imaging(_write(tmp_path, {k: v for k, v in GOOD.items() if k != "K"}))
    with pytest.raises(ConfigError, match="no such file"):
        load_registration(tmp_path / "nowhere.json")
    (tmp_path / "reg.json").write_text("[1, 2]")
    with pytest.raises(ConfigError, match="expected a JSON object"):
        load_registration(tmp_path / "reg.json")


def test_prepare_uses_the_given_calibration_and_registration_as_they_are(tmp_path):
    from models.scenario import load_scenario
    from sim.procedure.setup import GivenSetup, prepare
    from sim.procedure.twin import Twin

    imaging = load_imaging(_write(tmp_path, GOOD))
    registration = np.eye(4)
    registration[:3, 3] = [10.0, -20.0, 30.0]
    given = GivenSetup(imaging, registration, "cal.json", "reg.json")
    setup = prepare(Twin(load_scenario()), given)
    assert setup.imaging is imaging
    np.testing.assert_array_equal(setup.robot_marker_from_robot_base, registration)
    assert setup.calibration_scores == {"from_file": "cal.json"}
    assert setup.registration_scores == {"from_file": "reg.json"}
