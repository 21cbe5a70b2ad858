"""``distalnav run``'s device flags with recorded files in place of the devices."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from hardware.dicom_shot import new_series, write_shot
from hardware.interface import XrayShot
from models.scenario import load_scenario
from sim.procedure.trial import run_trial

BASE = load_scenario()
FAST = replace(BASE, errors=replace(BASE.errors, calibration=False))


def _dicom_shot(path, pixels):
    series = new_series("recorded")
    write_shot(path, XrayShot(image=pixels, timestamp_s=0.0), series, 1)


def test_an_ndi_tracker_is_opened_with_the_scenario_s_tool_definitions(tmp_path):
    """``--tracker ndi:dummy`` (the package's offline mode) behind the run's devices: every
    marker of ``[tracker.ndi]`` polled, each missing with NDI's reason."""
    pytest.importorskip("sksurgerynditracker")
    from hardware.ndi_tracker import NdiTracker
    from sim.procedure.twin import Twin

    roms = {}
    for name in ("bone", "robot", "carm"):
        roms[f"{name}_rom"] = str(tmp_path / f"{name}.rom")
        (tmp_path / f"{name}.rom").write_bytes(b"a tool definition")
    ndi = replace(FAST.tracker.ndi, **roms)
    twin = Twin(replace(FAST, tracker=replace(FAST.tracker, ndi=ndi)), tracker="ndi:dummy")
    tracker = twin.devices.tracker
    assert isinstance(tracker, NdiTracker) and tracker.markers == ("bone", "robot", "carm")
    frame = tracker.poll()
    assert frame.poses == {} and "MISSING" in frame.missing["bone"]


def test_a_dicom_shot_of_another_size_is_refused_with_the_sizes(tmp_path):
    _dicom_shot(tmp_path / "shot1.dcm", np.full((64, 64), 30000, np.uint16))
    report = run_trial(FAST, "frontoparallel", carm=f"dicom:{tmp_path}").report
    assert report["status"] == "refused"
    assert "64x64 px" in report["refusal_reason"] and "1024x1024" in report["refusal_reason"]


def test_a_camera_that_sees_no_marker_never_images(tmp_path):
    path = tmp_path / "dark.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 20.0, (256, 96), False)
    for _ in range(5):
        writer.write(np.zeros((96, 256), np.uint8))
    writer.release()
    result = run_trial(FAST, "oracle", tracker=f"camera:{path}")
    assert result.report["status"] == "refused"
    assert "no shot could be taken" in result.report["refusal_reason"]
    assert result.report["fluoro_shots"] == 0
    assert not any(cmd == ("laser", (True,)) for cmd in result.twin.robot.commands)


@pytest.mark.parametrize(("flag", "value"), [("tracker", "usb:0"), ("carm", "film:1")])
def test_an_unknown_device_spec_names_the_flag(flag, value):
    with pytest.raises(ValueError, match=f"--{flag}"):
        run_trial(FAST, "oracle", **{flag: value})
