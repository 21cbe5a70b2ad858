"""The NDI tracker through scikit-surgerynditracker, in the package's own dummy mode."""

from __future__ import annotations

import pytest

from hardware.interface import Tracker
from hardware.ndi_tracker import NdiTracker, ndi_configuration

pytest.importorskip("sksurgerynditracker")


@pytest.fixture
def roms(tmp_path):
    files = {}
    for name in ("bone", "robot", "carm"):
        files[name] = tmp_path / f"{name}.rom"
        files[name].write_bytes(b"a tool definition")
    return files


def test_the_dummy_reports_every_tool_missing_with_the_reason(roms):
    with NdiTracker("dummy", roms) as tracker:
        assert isinstance(tracker, Tracker)
        first = tracker.poll()
        assert first.poses == {} and set(first.missing) == {"bone", "robot", "carm"}
        assert all("MISSING or DISABLED" in why for why in first.missing.values())
        # the dummy's frame number never moves: the frame keeps its first timestamp (stale)
        assert tracker.poll().timestamp_s == first.timestamp_s


def test_configurations_for_each_kind_of_device(roms):
    paths = [str(p) for p in roms.values()]
    assert ndi_configuration("/dev/ttyUSB0", roms) == {
        "tracker type": "polaris",
        "serial port": "/dev/ttyUSB0",
        "romfiles": paths,
    }
    vega = ndi_configuration("192.168.1.20", roms)
    assert vega["tracker type"] == "vega" and vega["port"] == 8765
    assert ndi_configuration("vega.local:9000", roms)["port"] == 9000
    assert ndi_configuration("COM4", {}, kind="aurora")["tracker type"] == "aurora"


def test_a_missing_rom_or_none_at_all_is_refused_by_name(roms, tmp_path):
    with pytest.raises(ValueError, match=r"carm_rom.*no such file"):
        ndi_configuration("dummy", {**roms, "carm": tmp_path / "gone.rom"})
    with pytest.raises(ValueError, match=r"\[tracker.ndi\]"):
        NdiTracker("dummy", {})
    with pytest.raises(ValueError, match="serial port, the host or dummy"):
        ndi_configuration("", roms)
