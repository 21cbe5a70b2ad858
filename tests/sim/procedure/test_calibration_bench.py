"""`distalnav calibrate` through the devices: the twin's technician, or a person at a console."""

from __future__ import annotations

import io

import pytest

from hardware.console import ConsoleOperator
from models.scenario import load_scenario
from navigation.calibration.procedure import CalibrationError
from sim.procedure.calibration_bench import calibrate_on_devices
from sim.procedure.carm_calibration import PlateProtocol


def test_with_nobody_placing_the_plate_the_console_asks_retakes_and_refuses_with_reasons():
    """The twin's devices but a console operator: pressing Enter moves no plate, so the shots
    show no beads; each pose is asked for again with the reason, then the calibration stops."""
    said = io.StringIO()
    operator = ConsoleOperator(io.StringIO("\n" * 3), said)
    with pytest.raises(CalibrationError, match="pose 1 failed 3 takes") as err:
        calibrate_on_devices(
            load_scenario(), operator=operator, protocol=PlateProtocol(n_poses=3, tracker_frames=5)
        )
    assert "0 beads, fewer than 10" in str(err.value)
    lines = said.getvalue().splitlines()
    assert lines[0].startswith("place the calibration plate in pose 1 of 3") and "Enter" in lines[0]
    assert "(take 3)" in lines[4] and lines[5].endswith("take it again")


def test_the_operator_s_input_ending_stops_the_calibration():
    operator = ConsoleOperator(io.StringIO(""), io.StringIO())
    with pytest.raises(EOFError, match="input ended"):
        calibrate_on_devices(load_scenario(), operator=operator, protocol=PlateProtocol(n_poses=3))


@pytest.mark.slow
def test_the_full_protocol_on_the_twin_s_devices_reaches_the_figures_of_the_issue():
    """8 poses, 600 frames each (10 s at 60 Hz), the twin's technician: as good as the twin's
    internal protocol (here 0.071 px, focal 0.007 %, 0.041 mm / 0.007 deg; about 20 s)."""
    bench = calibrate_on_devices(load_scenario())
    assert bench.devices == {"carm": "sim", "tracker": "sim"}
    assert bench.result.calibration.reprojection_rms_px <= 0.3
    assert bench.scores["focal_error_pct"] <= 0.5
    assert bench.scores["carm_marker_from_xray_error_mm"] <= 0.2
    assert bench.scores["carm_marker_from_xray_error_deg"] <= 0.05
