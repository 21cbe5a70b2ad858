"""The MuJoCo scene as Rerun primitives: one entity per body, its geoms below it (mesh-free).

The entity tree mirrors the body tree under :data:`~sim.recording.paths.SCENE`; each body's
``Transform3D`` is its pose in its parent body (mm), logged once for welded bodies and per frame
on the ``sim_time`` timeline for bodies with joints or mocap.  Geoms map to ``Boxes3D``,
``Cylinders3D``, ``Capsules3D`` and ``Ellipsoids3D`` (spheres too) with their local pose and their
material's colour; translucent materials (the thigh's soft tissue) are drawn as a translucent fill
with a wireframe so the bone and nail show through.  The markers' LEDs become ``Points3D``; the
negative-space geoms (group 4: holes, canal), the floor plane and meshes are left out.
"""

from __future__ import annotations

import mujoco
import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from sim.recording.paths import SCENE, TIMELINE, body_part
from sim.recording.replay import Replay
from sim.scene import names
from sim.units import mm_from_m

GEOM = mujoco.mjtGeom
SOLID = rr.components.FillMode.Solid
TRANSLUCENT = rr.components.FillMode.TransparentFillMajorWireframe
SHOWN_GROUPS = (names.VISUAL_GROUP, 2)


def body_paths(model: mujoco.MjModel) -> list[str]:
    """Entity path of every body (index = body id); the world body is :data:`SCENE` itself."""
    paths = [SCENE]
    for b in range(1, model.nbody):
        paths.append(f"{paths[model.body_parentid[b]]}/{body_part(model.body(b).name)}")
    return paths


def log_geometry(rec: rr.RecordingStream, model: mujoco.MjModel) -> None:
    """Static: every shown geom in its body's frame (mm), and the LEDs as points."""
    paths = body_paths(model)
    leds: dict[int, list[int]] = {}
    used: set[str] = set()
    for g in range(model.ngeom):
        body, group = int(model.geom_bodyid[g]), int(model.geom_group[g])
        if group == names.LED_GROUP and GEOM(int(model.geom_type[g])) == GEOM.mjGEOM_SPHERE:
            leds.setdefault(body, []).append(g)
            continue
        if group not in SHOWN_GROUPS:
            continue
        archetype = geom_archetype(model, g)
        if archetype is None:
            continue
        part = body_part(model.geom(g).name.rsplit("/", 1)[-1]) or f"geom_{g}"
        path = f"{paths[body]}/{part}"
        if path in used:
            path = f"{path}_{g}"
        used.add(path)
        rec.log(path, archetype, static=True)
    for body, geoms in leds.items():
        rec.log(
            f"{paths[body]}/leds",
            rr.Points3D(
                mm_from_m(model.geom_pos[geoms]),
                radii=mm_from_m(model.geom_size[geoms, 0]),
                colors=[_rgba(model, g) for g in geoms],
            ),
            static=True,
        )


def geom_archetype(model: mujoco.MjModel, g: int):
    """The Rerun primitive of geom ``g`` in its body's frame (mm), or None for an unmapped type."""
    kind = GEOM(int(model.geom_type[g]))
    size = mm_from_m(model.geom_size[g])
    centre = mm_from_m(model.geom_pos[g])
    rotation = Rotation.from_quat(model.geom_quat[g], scalar_first=True)
    quat = rr.Quaternion(xyzw=rotation.as_quat())
    rgba = _rgba(model, g)
    style = {"colors": [rgba], "fill_mode": SOLID if rgba[3] >= 250 else TRANSLUCENT}
    if kind == GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], centers=[centre], quaternions=[quat], **style)
    if kind == GEOM.mjGEOM_CYLINDER:
        return rr.Cylinders3D(
            lengths=[2 * size[1]], radii=[size[0]], centers=[centre], quaternions=[quat], **style
        )
    if kind == GEOM.mjGEOM_CAPSULE:  # Rerun's capsule runs from its origin along +z
        start = centre - rotation.apply([0.0, 0.0, size[1]])
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[start],
            quaternions=[quat],
            **style,
        )
    if kind in (GEOM.mjGEOM_ELLIPSOID, GEOM.mjGEOM_SPHERE):
        half = size if kind == GEOM.mjGEOM_ELLIPSOID else np.full(3, size[0])
        return rr.Ellipsoids3D(half_sizes=[half], centers=[centre], quaternions=[quat], **style)
    return None


def log_body_poses(rec: rr.RecordingStream, model: mujoco.MjModel, replay: Replay) -> None:
    """Each body's pose in its parent (mm): static for welded bodies, per frame for the rest."""
    paths = body_paths(model)
    times = rr.TimeColumn(TIMELINE, duration=replay.times_s)
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        local = np.linalg.inv(replay.world_from_body[:, parent]) @ replay.world_from_body[:, b]
        quats = Rotation.from_matrix(local[:, :3, :3]).as_quat()  # x, y, z, w
        moving = model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0
        if moving and len(replay.times_s) > 1:
            rec.send_columns(
                paths[b],
                indexes=[times],
                columns=rr.Transform3D.columns(translation=local[:, :3, 3], quaternion=quats),
            )
        else:
            rec.log(
                paths[b],
                rr.Transform3D(
                    translation=local[-1, :3, 3], quaternion=rr.Quaternion(xyzw=quats[-1])
                ),
                static=True,
            )


def _rgba(model: mujoco.MjModel, g: int) -> tuple[int, int, int, int]:
    mat = model.geom_matid[g]
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
    return tuple(round(255 * float(c)) for c in np.clip(rgba, 0.0, 1.0))
