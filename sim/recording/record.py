"""``record_trial``: one trial as a Rerun ``.rrd`` file with its default blueprint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from sim.procedure.trial import TrialResult
from sim.recording.axes import (
    log_beam,
    log_drilled,
    log_recovered_axes,
    log_target_axes,
    log_true_axes,
)
from sim.recording.blueprint import default_blueprint
from sim.recording.geoms import log_body_poses, log_geometry
from sim.recording.paths import WORLD
from sim.recording.replay import cycles_at, replay, select_frames, trial_frames
from sim.recording.series import log_report, log_robot_joints, log_series, log_states
from sim.recording.shots import log_shots

APPLICATION_ID = "distalnav"


def record_trial(result: TrialResult, path: Path) -> Path:
    """Write ``result`` to the Rerun file ``path`` (parents created) and return the path.

    Uses its own ``RecordingStream`` (no global state), so recordings can be written in parallel.
    The scene is in the twin's ``world`` frame in millimetres, +z up; time is ``sim_time``
    (seconds of simulated time).  See the package docstring for what is recorded.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    twin = result.twin
    report = result.report
    name = f"{report.get('scenario', twin.scenario.name)} {report.get('method', '')}".strip()
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(path, default_blueprint=default_blueprint())
    try:
        rec.send_recording_name(name)
        rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        frames = trial_frames(result)
        times = np.array([f.time_s for f in frames])
        index = select_frames(len(frames), [s.timestamp_s for s, _ in result.shots], times)
        poses = replay(twin.scene, frames, index)
        cycles = cycles_at(result, poses)
        log_geometry(rec, twin.model)
        log_body_poses(rec, twin.model, poses)
        log_true_axes(rec, result)
        log_shots(rec, result, poses)
        log_recovered_axes(rec, result, poses)
        log_target_axes(rec, result)
        if cycles:
            log_beam(rec, result, poses, cycles)
        log_drilled(rec, result)
        log_robot_joints(rec, result)
        log_series(rec, result, poses, cycles)
        log_states(rec, result)
        log_report(rec, report)
        rec.flush()
    finally:
        rec.disconnect()
    return path
