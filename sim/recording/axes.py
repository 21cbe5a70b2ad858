"""3-D overlays in the scene: true, recovered and targeted hole axes, the laser beam, the drilling.

- true axes (green): static children of the nail body, from the hole sites (the deformed nail);
- recovered axes (orange): each shot's recovery taken to world through the true shot pose, then
  into the nail body's frame at that moment, so they move with the leg (recovery error only);
- target axes (cyan): the controller's targets in the ``bone_marker`` frame, children of the
  marker's body (recovery, calibration and tracking error together), from when they were set;
- the laser beam (red) and its dot on the skin, per frame while the laser is on;
- the drilled axes (magenta), world, from when each hole was drilled.
All lengths are mm; the beam is drawn to 100 mm past its closest approach to the aimed hole.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from navigation.geometry import Axis, invert
from navigation.guidance import State
from sim.procedure.trial import TrialResult
from sim.recording.geoms import body_paths
from sim.recording.paths import DRILLED, LASER, TIMELINE
from sim.recording.replay import Replay
from sim.scene import names
from sim.units import mm_from_m

HALF_LENGTH_MM = 120.0
BEAM_PAST_HOLE_MM = 100.0
BEAM_DEFAULT_MM = 600.0
TRUE_COLOUR = (40, 220, 90)
RECOVERED_COLOUR = (255, 140, 0)
TARGET_COLOUR = (0, 200, 255)
BEAM_COLOUR = (255, 30, 30)
DRILLED_COLOUR = (230, 0, 230)


def segments(axes: dict[str, Axis], half_mm: float = HALF_LENGTH_MM) -> list[np.ndarray]:
    """Each axis as a (2, 3) strip from ``-half_mm`` to ``+half_mm`` about its point."""
    return [np.array([a.at(-half_mm), a.at(half_mm)]) for a in axes.values()]


def log_true_axes(rec: rr.RecordingStream, result: TrialResult) -> None:
    """Static: the true hole axes in their body's frame (the nail), mm."""
    model = result.twin.model
    paths = body_paths(model)
    by_body: dict[int, dict[str, Axis]] = {}
    for hole in result.twin.scene.parts.nail.holes:
        site = model.site(names.hole_site(hole.name)).id
        direction = Rotation.from_quat(model.site_quat[site], scalar_first=True).apply([0, 0, 1])
        axis = Axis(mm_from_m(model.site_pos[site]), direction)
        by_body.setdefault(int(model.site_bodyid[site]), {})[hole.name] = axis
    for body, axes in by_body.items():
        rec.log(
            f"{paths[body]}/true_axes",
            rr.LineStrips3D(segments(axes), radii=0.5, colors=[TRUE_COLOUR], labels=list(axes)),
            static=True,
        )


def log_recovered_axes(rec: rr.RecordingStream, result: TrialResult, replay: Replay) -> None:
    """Each ok recovery's axes in the nail body's frame, from its shot's time on."""
    model = result.twin.model
    nail = model.body(names.NAIL).id
    path = f"{body_paths(model)[nail]}/recovered_axes"
    for i, (shot, recovery) in enumerate(result.shots):
        rec.set_time(TIMELINE, duration=shot.timestamp_s)
        if not recovery.ok:
            continue
        row = replay.nearest(shot.timestamp_s)
        poses = result.shot_poses
        world_from_xray = poses[i] if i < len(poses) else replay.world_from_xray[row]
        nail_from_xray = invert(replay.world_from_body[row, nail]) @ world_from_xray
        axes = {h.name: h.axis_xray.transformed(nail_from_xray) for h in recovery.holes}
        rec.log(
            path,
            rr.LineStrips3D(
                segments(axes), radii=0.5, colors=[RECOVERED_COLOUR], labels=list(axes)
            ),
        )


def log_target_axes(rec: rr.RecordingStream, result: TrialResult) -> None:
    """The controller's targets (``bone_marker`` frame), from when they were first set."""
    controller = result.controller
    if not controller.targets:
        return
    set_at = [t for t, state, _ in controller.log.transitions if state is State.TARGET_SET]
    rec.set_time(TIMELINE, duration=set_at[0] if set_at else 0.0)
    axes = {t.name: t.axis_bone_marker for t in controller.targets}
    marker = result.twin.model.body(names.marker_body("bone")).id
    rec.log(
        f"{body_paths(result.twin.model)[marker]}/target_axes",
        rr.LineStrips3D(segments(axes), radii=0.5, colors=[TARGET_COLOUR], labels=list(axes)),
    )


def log_beam(rec: rr.RecordingStream, result: TrialResult, replay: Replay, cycles: list) -> None:
    """The beam (world, mm) at every frame the laser is on, cleared when it goes off."""
    was_on = False
    for row, cycle in enumerate(cycles):
        rec.set_time(TIMELINE, duration=replay.times_s[row])
        if not cycle.laser_on:
            if was_on:
                for child in ("beam", "dot"):  # flat clears: recursive ones are deprecated
                    rec.log(f"{LASER}/{child}", rr.Clear())
            was_on = False
            continue
        was_on = True
        start, direction = replay.beam_point[row], replay.beam_direction[row]
        length = BEAM_DEFAULT_MM
        if cycle.hole in replay.holes:
            centre = replay.holes[cycle.hole][0][row]
            length = max((centre - start) @ direction + BEAM_PAST_HOLE_MM, 1.0)
        strip = np.array([start, start + length * direction])
        rec.log(f"{LASER}/beam", rr.LineStrips3D([strip], radii=0.6, colors=[BEAM_COLOUR]))
        dot = replay.laser_dot[row]
        if np.all(np.isfinite(dot)):
            rec.log(f"{LASER}/dot", rr.Points3D([dot], radii=2.0, colors=[BEAM_COLOUR]))


def log_drilled(rec: rr.RecordingStream, result: TrialResult) -> None:
    """Each drilled hole's drill axis (world, mm: from the rear sensor to 100 mm into the bone),
    from the last cycle that guided it."""
    cycles = result.controller.log.cycles
    end = float(result.twin.data.time)
    rear_mm = result.twin.scene.parts.drill.sensor_distance_from_tip_mm
    for name, done in result.drilled.items():
        times = [c.time_s for c in cycles if c.hole == name and c.laser_on]
        rec.set_time(TIMELINE, duration=max(times) if times else end)
        axis = done.drill_axis
        rec.log(
            f"{DRILLED}/{name}",
            rr.LineStrips3D(
                [np.array([axis.at(-rear_mm), axis.at(100.0)])],
                radii=0.8,
                colors=[DRILLED_COLOUR],
                labels=[name],
            ),
        )
