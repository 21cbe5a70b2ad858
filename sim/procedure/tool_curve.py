"""Seed 000's pre-operative "tool curve" database, built with the twin's renderer.

The undeformed nail (``NailDeformation()``) is imaged with the C-arm's ``orbital_deg`` set to the
protocol's angles (0, 5, 10, 15, 20 deg).  At true lateral the orbital axis is vertical (world z):
perpendicular both to the nail (world x) and to the beam, so it tilts the hole axes away from the
beam within the plane of the nail, and the holes shrink along the nail.  Each hole's area is
measured with the navigation's own :func:`navigation.recovery.toolcurve.hole_areas`; its angle is
the true angle between the hole axis and the ray through the hole's centre (the central ray is
``orbital_deg`` off, the holes ~1.4 deg either side of it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # for ``python -m sim.procedure.tool_curve``

import numpy as np

from models.nail import NailDeformation
from models.scenario import Scenario, load_scenario
from navigation.geometry import Axis
from navigation.recovery.toolcurve import ToolCurve, hole_areas
from sim.cases.truth import true_axes_xray
from sim.scene import build_scene
from sim.xray.shot import take_shot

PROTOCOL_DEG = (0.0, 5.0, 10.0, 15.0, 20.0)
TEST_DEG = tuple(float(a) for a in range(2, 21, 2))


@dataclass(frozen=True)
class TiltShot:
    """One shot at a known orbital tilt, with each hole's truth (sim only)."""

    image: np.ndarray
    K: np.ndarray
    orbital_deg: float
    truth_xray: dict[str, Axis]


def ray_tilt_deg(axis: Axis, K: np.ndarray | None = None) -> float:
    """Angle (deg) between a hole axis and the ray from the source through its centre."""
    ray = np.asarray(axis.point_mm, float)
    ray = ray / np.linalg.norm(ray)
    cos = abs(float(np.dot(ray, axis.direction)))
    return float(np.degrees(np.arccos(min(cos, 1.0))))


def render_tilts(
    angles_deg, seed: int = 0, base: Scenario | None = None, leg_position_mm=None
) -> list[TiltShot]:
    """Shots of the undeformed nail at each orbital angle (deg)."""
    base = base or load_scenario()
    nail = replace(base.nail, deformation=NailDeformation())
    leg = base.leg if leg_position_mm is None else replace(base.leg, position_mm=leg_position_mm)
    base = replace(base, nail=nail, leg=leg)
    rng = np.random.default_rng(seed)
    shots = []
    for angle in angles_deg:
        scenario = replace(base, carm=replace(base.carm, orbital_deg=float(angle)))
        scene = build_scene(scenario)
        data = scene.make_data()
        image = take_shot(scene, data, scenario.xray, rng)
        K = scene.parts.carm.intrinsics()
        shots.append(TiltShot(image, K, float(angle), true_axes_xray(scene, data)))
    return shots


def database(shots: list[TiltShot]) -> np.ndarray:
    """(n, 4) table: orbital_deg, hole index, true ray tilt (deg), measured area (px^2)."""
    rows = []
    for shot in shots:
        blobs, _ = hole_areas(shot.image)
        truth = list(shot.truth_xray.values())  # most distal first, as hole_areas orders them
        if len(blobs) < len(truth):
            raise RuntimeError(f"{len(blobs)} holes found at {shot.orbital_deg:g} deg")
        for i, (blob, axis) in enumerate(zip(blobs, truth, strict=False)):
            rows.append((shot.orbital_deg, i, ray_tilt_deg(axis), blob.area_px))
    return np.array(rows)


def build_tool_curve(
    angles_deg=PROTOCOL_DEG,
    seed: int = 0,
    save: str | Path | None = None,
    base: Scenario | None = None,
) -> tuple[dict[str, ToolCurve], np.ndarray]:
    """The protocol's database and one fitted curve per hole, imaged in ``base`` (default: the
    default scenario); ``save`` writes the table (CSV)."""
    shots = render_tilts(angles_deg, seed=seed, base=base)
    table = database(shots)
    names = list(shots[0].truth_xray)
    curve = {
        name: ToolCurve.fit(table[table[:, 1] == i, 2], table[table[:, 1] == i, 3])
        for i, name in enumerate(names)
    }
    if save is not None:
        np.savetxt(
            save, table, delimiter=",", header="orbital_deg,hole,angle_deg,area_px", fmt="%.4f"
        )
    return curve, table


if __name__ == "__main__":
    curve, table = build_tool_curve()
    print("orbital_deg hole angle_deg area_px fit_px")
    names = list(curve)
    for row in table:
        fit = curve[names[int(row[1])]].area(row[2])
        print(f"{row[0]:6.1f} {int(row[1])} {row[2]:6.2f} {row[3]:8.1f} {fit:8.1f}")
    print("curve", curve)
