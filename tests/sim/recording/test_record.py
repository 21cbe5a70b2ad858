"""The trial recording: an oracle run written to ``.rrd``, checked by ``rerun rrd verify``."""

from __future__ import annotations

import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from models.scenario import load_scenario
from navigation.calibration.refine import project
from navigation.geometry import Axis
from navigation.guidance import State
from sim.procedure.trial import run_trial
from sim.recording import record_trial
from sim.recording.paths import ANGLE_SERIES, LASER, XRAY_IMAGE
from sim.recording.replay import cycles_at, replay, select_frames, trial_frames
from sim.recording.series import true_beam_errors
from sim.recording.shots import axes_pixels, true_pixels

MAX_BYTES = 20 * 1024 * 1024
RERUN = Path(sys.executable).with_name("rerun")


@pytest.fixture(scope="module")
def oracle_run():
    """The default scenario's oracle run, calibration and registration exact (no plate shots or
    hand-eye poses: the recording is the subject here, not the set-up)."""
    scenario = load_scenario()
    scenario = replace(scenario, errors=replace(scenario.errors, calibration=False, robot=False))
    return run_trial(scenario, "oracle")


def _rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(RERUN), *args], capture_output=True, text=True, timeout=60, check=False
    )


def test_the_oracle_run_records_a_file_rerun_verifies(oracle_run, tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DeprecationWarning)
        path = record_trial(oracle_run, tmp_path / "out" / "run.rrd")
    deprecated = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert not deprecated, deprecated  # e.g. Rerun's recursive clears
    assert path == tmp_path / "out" / "run.rrd"
    assert path.is_file()
    assert 0 < path.stat().st_size < MAX_BYTES
    verify = _rerun("rrd", "verify", str(path))
    assert verify.returncode == 0, verify.stdout + verify.stderr
    printed = _rerun("rrd", "print", str(path))
    assert printed.returncode == 0, printed.stderr
    for entity in (XRAY_IMAGE, f"{LASER}/beam", f"{ANGLE_SERIES}/true", "world/scene/leg/thigh"):
        assert f"/{entity}" in printed.stdout, entity


def test_trial_keeps_a_state_per_cycle_and_the_shot_pose(oracle_run):
    assert len(oracle_run.frames) == len(oracle_run.controller.log.cycles)
    assert len(oracle_run.shot_poses) == len(oracle_run.shots) >= 1
    times = [f.time_s for f in oracle_run.frames]
    assert times == [c.time_s for c in oracle_run.controller.log.cycles]


def test_oracle_recovery_projects_onto_the_truth_in_the_shot(oracle_run):
    """With exact calibration the recovered (navigation's K) and true (twin's camera) hole
    centres coincide in the image; the replayed shot-time state gives the same truth."""
    frames = trial_frames(oracle_run)
    times = np.array([f.time_s for f in frames])
    poses = replay(oracle_run.twin.scene, frames, select_frames(len(frames), [], times))
    shot, recovery = oracle_run.shots[0]
    row = poses.nearest(shot.timestamp_s)
    xray_from_world = np.linalg.inv(oracle_run.shot_poses[0])
    truths = {
        n: Axis(c[row], d[row]).transformed(xray_from_world) for n, (c, d) in poses.holes.items()
    }
    carm = oracle_run.twin.scene.parts.carm
    _, true_px, _ = axes_pixels(truths, lambda p: true_pixels(carm, False, p))
    imaging = oracle_run.controller.imaging
    recovered = {h.name: h.axis_xray for h in recovery.holes}
    _, rec_px, _ = axes_pixels(recovered, lambda p: project(p, imaging.K, imaging.distortion))
    np.testing.assert_allclose(rec_px, true_px, atol=0.05)
    assert np.all((true_px > 0) & (true_px < carm.image_size_px))


def test_the_true_beam_error_is_small_while_the_oracle_guides(oracle_run):
    frames = trial_frames(oracle_run)
    times = np.array([f.time_s for f in frames])
    poses = replay(oracle_run.twin.scene, frames, select_frames(len(frames), [], times))
    cycles = cycles_at(oracle_run, poses)
    angle_deg, distance_mm = true_beam_errors(poses, cycles)
    guided = np.array([c.state in (State.AIMED, State.DRILL_ALIGNED) for c in cycles])
    assert guided.any()
    assert np.nanmax(angle_deg[guided]) < 1.0
    assert np.nanmax(distance_mm[guided]) < 1.0
