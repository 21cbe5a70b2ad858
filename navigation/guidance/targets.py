"""Hole axes moved from the shot's ``xray`` frame into the bone marker's, where they stay valid.

At exposure the tracker sees the C-arm's marker and the bone marker; with the calibrated
``carm_marker_from_xray`` (seed 000, eq. 6) a recovered axis goes

    bone_marker_from_xray = inv(tracker_from_bone_marker) @ tracker_from_carm_marker
                            @ carm_marker_from_xray

and from then on follows the bone, whatever the leg or the C-arm does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from navigation.geometry import Axis, invert
from navigation.recovery import Recovery


@dataclass(frozen=True)
class HoleTarget:
    """One hole's axis in the ``bone_marker`` frame (point at the hole centre, mm) and the
    recovery's quality figures for it."""

    name: str
    axis_bone_marker: Axis
    quality: dict[str, float] = field(default_factory=dict)


def bone_marker_from_xray(
    tracker_from_bone_marker: npt.ArrayLike,
    tracker_from_carm_marker: npt.ArrayLike,
    carm_marker_from_xray: npt.ArrayLike,
) -> np.ndarray:
    """(4, 4) the shot's ``xray`` frame in the bone marker's, mm."""
    return (
        invert(tracker_from_bone_marker)
        @ np.asarray(tracker_from_carm_marker, dtype=np.float64)
        @ np.asarray(carm_marker_from_xray, dtype=np.float64)
    )


def targets_from_recovery(
    recovery: Recovery, bone_marker_from_xray_: npt.ArrayLike
) -> tuple[HoleTarget, ...]:
    """Every recovered hole as a :class:`HoleTarget`; a refused recovery raises ValueError."""
    if not recovery.ok:
        raise ValueError(f"no targets from a refused recovery: {recovery.reason}")
    return tuple(
        HoleTarget(h.name, h.axis_xray.transformed(bone_marker_from_xray_), dict(h.quality))
        for h in recovery.holes
    )
