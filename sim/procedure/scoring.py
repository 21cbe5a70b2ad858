"""Scoring a guided hole against the twin's truth (docs/design.md, ``report.json``).

- angular error: between the guided laser beam and the true hole axis;
- entry and exit errors: where the beam crosses the planes perpendicular to the true axis at its
  lateral and medial crossings of the femur's outer cortex, the distance to the true axis there
  (Yaniv & Joskowicz's entry/exit measure, on the bone);
- ``drill_passes`` and ``clearance_mm``: along the hole's length through the nail (the nail's
  diameter, centred on the hole), the smallest margin between the hole's wall and the drill bit,
  whose cross-section in a plane across the hole is bounded by a circle of radius
  ``bit_radius / cos(tilt)`` around the drill axis's crossing.  Negative: the bit cuts the nail.

All in mm and rad, ``world`` frame (sim only).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from navigation.geometry import Axis, angle_between, intersect_plane
from sim.scene import names
from sim.units import m_from_mm, mm_from_m

CLEARANCE_SAMPLES = 23


@dataclass(frozen=True)
class HoleScore:
    angular_error_deg: float
    entry_error_mm: float
    exit_error_mm: float
    clearance_mm: float
    drill_passes: bool


def cortex_crossings(model: mujoco.MjModel, data: mujoco.MjData, axis: Axis) -> tuple:
    """The two points (3,) mm where ``axis`` (world, mm) crosses the femur's outer surface: the
    first one met coming from the ``+direction`` side, then the one from the other side.

    The femur's solid geoms are ray-cast from 500 mm out on each side.
    """
    femur = model.body(names.FEMUR).id
    geoms = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == femur and model.geom_group[g] != names.CUT_GROUP
    ]
    ends = []
    for sign in (1.0, -1.0):
        start = axis.point_mm + sign * 500.0 * axis.direction
        direction = -sign * axis.direction
        best = np.inf
        for g in geoms:
            d = mujoco.mju_rayGeom(
                data.geom_xpos[g],
                data.geom_xmat[g],
                model.geom_size[g],
                m_from_mm(start),
                direction,
                model.geom_type[g],
            )
            if d >= 0:
                best = min(best, mm_from_m(d))
        if not np.isfinite(best):
            raise ValueError("the hole axis does not cross the femur")
        ends.append(start + best * direction)
    return ends[0], ends[1]


def offset_in_plane(beam: Axis, truth: Axis, point_mm: np.ndarray) -> float:
    """Distance from ``point_mm`` (on ``truth``) to where ``beam`` crosses the plane through it
    perpendicular to ``truth``, mm."""
    crossing = intersect_plane(beam, point_mm, truth.direction)
    return float(np.linalg.norm(np.asarray(crossing) - point_mm))


def drill_clearance_mm(
    drill: Axis, hole: Axis, hole_radius_mm: float, bit_radius_mm: float, length_mm: float
) -> float:
    """Smallest margin between the hole wall and the bit over ``length_mm`` of hole (centred)."""
    tilt = angle_between(drill, hole)
    if tilt >= np.radians(80.0):
        return -np.inf
    reach = bit_radius_mm / np.cos(tilt)
    margins = []
    for s in np.linspace(-length_mm / 2, length_mm / 2, CLEARANCE_SAMPLES):
        centre = hole.point_mm + s * hole.direction
        crossing = np.asarray(intersect_plane(drill, centre, hole.direction))
        margins.append(hole_radius_mm - (np.linalg.norm(crossing - centre) + reach))
    return float(min(margins))


def score_hole(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    truth: Axis,
    beam: Axis | None,
    drill: Axis | None,
    *,
    hole_radius_mm: float,
    bit_radius_mm: float,
    nail_diameter_mm: float,
) -> HoleScore:
    """A hole's score; ``beam`` is the guided laser (None if never aimed), ``drill`` the axis the
    surgeon drilled along (None if not drilled)."""
    nan = float("nan")
    angular = entry = exit_ = nan
    if beam is not None:
        angular = float(np.degrees(angle_between(beam, truth)))
        first, second = cortex_crossings(model, data, truth)
        # the beam comes from the robot's side: the crossing it meets first is the entry
        ahead = (second - first) @ beam.direction > 0
        lateral, medial = (first, second) if ahead else (second, first)
        entry = offset_in_plane(beam, truth, lateral)
        exit_ = offset_in_plane(beam, truth, medial)
    clearance = nan
    if drill is not None:
        clearance = drill_clearance_mm(
            drill, truth, hole_radius_mm, bit_radius_mm, nail_diameter_mm
        )
    return HoleScore(angular, entry, exit_, clearance, bool(clearance >= 0.0))
