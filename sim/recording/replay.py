"""Replaying a trial's captured states: every body's world pose and the beam at each frame.

``sim.procedure.trial`` keeps a :class:`~sim.procedure.trial.StateFrame` (qpos and mocap poses)
after every controller cycle; ``mj_kinematics`` on a scratch ``MjData`` turns each back into
poses.  Everything here is in the ``world`` frame, millimetres.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.procedure.surgeon import beam_world, skin_dot
from sim.procedure.trial import StateFrame, TrialResult
from sim.scene import Scene, names
from sim.units import pose_mm
from sim.xray.render import world_from_xray

MAX_FRAMES = 3000  # animation frames kept; longer runs are subsampled evenly


@dataclass(frozen=True)
class Replay:
    """Poses at the selected frames ``index`` (into ``TrialResult.frames``), all world, mm.

    ``world_from_body`` is (N, nbody, 4, 4); ``beam_point``/``beam_direction`` (N, 3) the laser
    beam (emitter, unit direction); ``laser_dot`` (N, 3) where it meets the skin (NaN: misses);
    ``world_from_xray`` (N, 4, 4) the C-arm's ``xray`` frame; ``holes`` maps a hole name to its
    true (centres (N, 3), directions (N, 3))."""

    index: np.ndarray
    times_s: np.ndarray
    world_from_body: np.ndarray
    beam_point: np.ndarray
    beam_direction: np.ndarray
    laser_dot: np.ndarray
    world_from_xray: np.ndarray
    holes: dict[str, tuple[np.ndarray, np.ndarray]]

    def nearest(self, time_s: float) -> int:
        """Row of the frame closest in time to ``time_s`` (s)."""
        return int(np.argmin(np.abs(self.times_s - time_s)))


def trial_frames(result: TrialResult) -> list[StateFrame]:
    """The captured frames, or the final state alone for a result without them."""
    return list(result.frames) or [StateFrame.capture(result.twin.data)]


def select_frames(n_frames: int, keep_times: list[float], times_s: np.ndarray) -> np.ndarray:
    """At most about :data:`MAX_FRAMES` evenly spaced frame indices, plus the last one and the
    frames closest to ``keep_times`` (s, e.g. the shots)."""
    stride = max(1, int(np.ceil(n_frames / MAX_FRAMES)))
    keep = [int(np.argmin(np.abs(times_s - t))) for t in keep_times]
    every = np.arange(0, n_frames, stride)
    return np.unique(np.concatenate([every, [n_frames - 1], keep]).astype(int))


def replay(scene: Scene, frames: list[StateFrame], index: np.ndarray) -> Replay:
    """Forward kinematics of ``frames[index]`` (see :class:`Replay`)."""
    model = scene.model
    data = mujoco.MjData(model)
    hole_names = [hole.name for hole in scene.parts.nail.holes]
    hole_sites = [model.site(names.hole_site(name)).id for name in hole_names]
    n = len(index)
    bodies = np.empty((n, model.nbody, 4, 4))
    beam_p, beam_d, dots = np.empty((n, 3)), np.empty((n, 3)), np.full((n, 3), np.nan)
    xrays = np.empty((n, 4, 4))
    centres = np.empty((len(hole_names), n, 3))
    directions = np.empty((len(hole_names), n, 3))
    for row, i in enumerate(index):
        frame = frames[i]
        data.qpos[:] = frame.qpos
        data.mocap_pos[:] = frame.mocap_pos
        data.mocap_quat[:] = frame.mocap_quat
        mujoco.mj_kinematics(model, data)
        for b in range(model.nbody):
            bodies[row, b] = pose_mm(data.xpos[b], data.xmat[b])
        beam = beam_world(model, data)
        beam_p[row], beam_d[row] = beam.point_mm, beam.direction
        with contextlib.suppress(ValueError):  # the beam misses the thigh: no dot
            dots[row] = skin_dot(model, data, beam)
        xrays[row] = world_from_xray(model, data)
        for h, site in enumerate(hole_sites):
            pose = pose_mm(data.site_xpos[site], data.site_xmat[site])
            centres[h, row], directions[h, row] = pose[:3, 3], pose[:3, 2]
    times = np.array([frames[i].time_s for i in index])
    holes = {name: (centres[h], directions[h]) for h, name in enumerate(hole_names)}
    return Replay(index, times, bodies, beam_p, beam_d, dots, xrays, holes)


def cycles_at(result: TrialResult, replay: Replay) -> list:
    """The controller ``Cycle`` of each replayed frame (``frames[i]`` follows ``cycles[i]``)."""
    cycles = result.controller.log.cycles
    if not cycles:
        return []
    if len(cycles) == len(result.frames):
        return [cycles[i] for i in replay.index]
    times = np.array([c.time_s for c in cycles])
    return [cycles[int(np.argmin(np.abs(times - t)))] for t in replay.times_s]
