"""The truth of a shot: each distal hole's axis in the shot's ``xray`` frame (sim only)."""

from __future__ import annotations

import mujoco

from models.nail import hole_frames
from navigation.geometry import Axis, invert
from sim.scene import Scene
from sim.scene.leg import world_from_femur
from sim.xray.render import world_from_xray


def true_axes_xray(scene: Scene, data: mujoco.MjData) -> dict[str, Axis]:
    """Each hole's true axis (point at its centre, direction along the hole) in ``xray``, mm."""
    xray_from_femur = invert(world_from_xray(scene.model, data)) @ world_from_femur(
        scene.scenario.leg
    )
    frames = hole_frames(scene.parts.nail, scene.scenario.nail.deformation)
    return {
        name: Axis((xray_from_femur @ f)[:3, 3], (xray_from_femur @ f)[:3, 2])
        for name, f in frames.items()
    }
