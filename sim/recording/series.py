"""Time series on ``sim_time``: the controller's beam residual against the beam's true error, the
laser, compute time, the controller's state and its log, and the final report.

- ``series/angle_deg/{guidance,true}`` and ``series/distance_mm/{guidance,true}``: the residual
  the controller computes from the encoders against its target (``Cycle.beam_angle_rad``,
  ``beam_distance_mm``) and the true error of the twin's beam against the true axis of the hole
  being aimed at (angle between the lines, deg; distance from the true hole centre to the beam,
  mm); only where the controller is aiming;
- ``series/laser_on`` (0/1) and ``series/compute_ms`` per cycle;
- ``state/controller`` as ``StateChange`` and ``log/controller`` as text, with the reasons;
- ``report``: ``report.json`` as a markdown document (static).
"""

from __future__ import annotations

import json

import numpy as np
import rerun as rr

from navigation.geometry import Axis, angle_between, point_to_axis_distance
from navigation.guidance import State
from sim.procedure.trial import TrialResult
from sim.recording.paths import (
    ANGLE_SERIES,
    COMPUTE_SERIES,
    DISTANCE_SERIES,
    LASER_SERIES,
    LOG,
    REPORT,
    STATE,
    TIMELINE,
)
from sim.recording.replay import Replay

GUIDANCE_COLOUR = (0, 200, 255)
TRUE_COLOUR = (40, 220, 90)
LEVELS = {State.REFUSED: rr.TextLogLevel.ERROR, State.LOST: rr.TextLogLevel.WARN}


def _send(rec: rr.RecordingStream, path: str, times: np.ndarray, values: np.ndarray) -> None:
    keep = np.isfinite(values)
    if keep.any():
        rec.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=times[keep])],
            columns=rr.Scalars.columns(scalars=values[keep]),
        )


JOINTS = ("j1_along_mm", "j2_across_mm", "j3_tilt_deg", "j4_arc_deg")


def log_robot_joints(rec: rr.RecordingStream, result: TrialResult) -> None:
    """With a real robot mirrored by the twin: ``series/joints/<joint>/{commanded,reported}``
    (mm, deg) over ``sim_time``, so commanded and reported can be compared."""
    history = getattr(result.twin.robot, "history", None)
    if not history:
        return
    times = np.array([t for t, _, _ in history])
    reported = np.array([j for _, _, j in history], dtype=float)
    commanded = np.array([c if c is not None else (np.nan,) * 4 for _, c, _ in history], float)
    for i, name in enumerate(JOINTS):
        scale = np.degrees(1.0) if name.endswith("_deg") else 1.0
        _send(rec, f"series/joints/{name}/reported", times, scale * reported[:, i])
        _send(rec, f"series/joints/{name}/commanded", times, scale * commanded[:, i])


def log_series(rec: rr.RecordingStream, result: TrialResult, replay: Replay, cycles: list) -> None:
    """The scalar series (see the module docstring)."""
    styles = {
        f"{ANGLE_SERIES}/guidance": ("controller residual", GUIDANCE_COLOUR),
        f"{ANGLE_SERIES}/true": ("true beam error", TRUE_COLOUR),
        f"{DISTANCE_SERIES}/guidance": ("controller residual", GUIDANCE_COLOUR),
        f"{DISTANCE_SERIES}/true": ("true beam error", TRUE_COLOUR),
        LASER_SERIES: ("laser on", (255, 30, 30)),
        COMPUTE_SERIES: ("cycle compute", (200, 200, 200)),
    }
    for path, (name, colour) in styles.items():
        rec.log(path, rr.SeriesLines(names=[name], colors=[colour], widths=[1.5]), static=True)
    log_cycles = result.controller.log.cycles
    times = np.array([c.time_s for c in log_cycles])
    if len(times):
        angles = np.degrees([c.beam_angle_rad for c in log_cycles])
        _send(rec, f"{ANGLE_SERIES}/guidance", times, angles)
        _send(
            rec,
            f"{DISTANCE_SERIES}/guidance",
            times,
            np.array([c.beam_distance_mm for c in log_cycles]),
        )
        _send(rec, LASER_SERIES, times, np.array([float(c.laser_on) for c in log_cycles]))
        _send(rec, COMPUTE_SERIES, times, np.array([c.compute_ms for c in log_cycles]))
    true_angle, true_distance = true_beam_errors(replay, cycles)
    _send(rec, f"{ANGLE_SERIES}/true", replay.times_s, true_angle)
    _send(rec, f"{DISTANCE_SERIES}/true", replay.times_s, true_distance)


def true_beam_errors(replay: Replay, cycles: list) -> tuple[np.ndarray, np.ndarray]:
    """Per replayed frame: the beam's angle to the aimed hole's true axis (deg) and the true hole
    centre's distance from the beam (mm); NaN where the controller is not aiming."""
    angle = np.full(len(cycles), np.nan)
    distance = np.full(len(cycles), np.nan)
    for row, cycle in enumerate(cycles):
        if cycle.hole not in replay.holes or not np.isfinite(cycle.beam_angle_rad):
            continue
        centres, directions = replay.holes[cycle.hole]
        truth = Axis(centres[row], directions[row])
        beam = Axis(replay.beam_point[row], replay.beam_direction[row])
        angle[row] = np.degrees(angle_between(beam, truth))
        distance[row] = float(point_to_axis_distance(truth.point_mm, beam))
    return angle, distance


def log_states(rec: rr.RecordingStream, result: TrialResult) -> None:
    """The controller's transitions: a ``StateChange`` per new state, a text line per change."""
    previous = None
    for time_s, state, reason in result.controller.log.transitions:
        rec.set_time(TIMELINE, duration=time_s)
        if state is not previous:
            rec.log(STATE, rr.StateChange(state=[state.value]))
            previous = state
        text = f"{state.value}: {reason}" if reason else state.value
        rec.log(
            f"{LOG}/controller", rr.TextLog(text, level=LEVELS.get(state, rr.TextLogLevel.INFO))
        )


def log_report(rec: rr.RecordingStream, report: dict) -> None:
    """``report.json`` as a static markdown document: a hole table and the full JSON."""
    lines = [
        f"# {report.get('status', '?')} ({report.get('method', '?')}, seed {report.get('seed')})",
        "",
    ]
    if report.get("refusal_reason"):
        lines += [f"**Refused:** {report['refusal_reason']}", ""]
    lines += [
        "| hole | angle (deg) | entry (mm) | exit (mm) | sensor hit | drill passes |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for hole in report.get("holes", []):
        cells = [
            _cell(hole.get(k)) for k in ("angular_error_deg", "entry_error_mm", "exit_error_mm")
        ]
        lines.append(
            f"| {hole['name']} | {' | '.join(cells)} | {hole.get('sensor_hit')} "
            f"| {hole.get('drill_passes')} |"
        )
    lines += ["", "```json", json.dumps(report, indent=2, default=str), "```"]
    rec.log(
        REPORT, rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True
    )


def _cell(value) -> str:
    return "-" if value is None else f"{value:.3f}"
