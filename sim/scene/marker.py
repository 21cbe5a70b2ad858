"""An IR-LED marker body: emissive LED spheres on a dark carrier plate."""

from __future__ import annotations

import numpy as np

from models.markers import LedMarker
from sim.scene import names
from sim.scene.shapes import GEOM, add_body, add_shape, translation

PLATE_HALF_THICKNESS_MM = 3.0


def carrier_back_mm(marker: LedMarker) -> float:
    """z of the carrier plate's back face in the marker frame (mm; the LEDs are at z = 0)."""
    return -marker.led_diameter_mm / 2 - 2 * PLATE_HALF_THICKNESS_MM


def add_marker(parent, owner: str, marker: LedMarker, parent_from_marker_mm: np.ndarray):
    """Add the marker of ``owner`` (bone, carm, robot, plate) at a pose in the parent frame."""
    body = add_body(parent, names.marker_body(owner), parent_from_marker_mm)
    pts = marker.points_mm
    lo = pts[:, :2].min(axis=0) - marker.plate_margin_mm
    hi = pts[:, :2].max(axis=0) + marker.plate_margin_mm
    # The carrier's face is tangent to the LED spheres: the lens stands proud of it on the LED's
    # body, so the carrier never hides part of a lens (docs/models.md §8).
    radius = marker.led_diameter_mm / 2
    centre = np.array([*(lo + hi) / 2, -radius - PLATE_HALF_THICKNESS_MM])
    add_shape(
        body,
        f"{names.marker_body(owner)}/plate",
        GEOM.mjGEOM_BOX,
        translation(centre),
        [*(hi - lo) / 2, PLATE_HALF_THICKNESS_MM],
        "plastic",
    )
    for i, led in enumerate(pts):
        add_shape(
            body,
            names.led_geom(owner, i),
            GEOM.mjGEOM_SPHERE,
            translation(led),
            [radius],
            "led",
            group=names.LED_GROUP,
        )
    return body
