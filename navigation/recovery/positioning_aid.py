"""Yaniv & Joskowicz's C-arm positioning aid: how far a shot is from fronto-parallel, and how to
turn the C-arm to make the holes round.

A through-hole of length ``L`` (the nail's thickness) and diameter ``d`` whose axis is tilted by
``a`` from the ray shows an outline narrowed across the tilt
(:func:`navigation.recovery.detection.hole_tilt_deg`), about 2 % per degree, far more than a thin
disc's ``cos a`` (``acos(minor/major)`` would read a 0.9 ratio as 26 deg where it is about 5 deg;
:func:`thin_disc_tilt_deg` gives it for comparison).  The tilt is a rotation about the ellipse's
major axis; its components about image x and image y are the C-arm's ``angular`` and
``orbital`` rotations, with the signs of the C-arm's convention (``FrontoparallelSettings``;
verified on rendered shots in tests/navigation/recovery/test_frontoparallel.py: at true lateral
image x is -world x, the femur axis, and image y is -world z, the vertical).  One ellipse cannot
tell the tilt's sign: :func:`positioning_aid` reports one of the two corrections (``+-``), and
:func:`resolve_sign` picks the right one from a second shot taken after a trial move (the aid's
loop: move by the aid, shoot, and if the holes got rounder keep going, otherwise the other sign).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from models.nail import NailDesign
from models.recovery_settings import FrontoparallelSettings
from navigation.recovery.detection import hole_tilt_deg
from navigation.recovery.ellipse import Ellipse
from navigation.recovery.result import Recovery

__all__ = ["PositioningAid", "positioning_aid", "resolve_sign", "thin_disc_tilt_deg"]


class PositioningAid(NamedTuple):
    """How far from fronto-parallel a shot is and one of the two C-arm corrections.

    ``score`` is 1 - the mean axis ratio (0 when fronto-parallel).  ``(angular_deg,
    orbital_deg)`` is the rotation that makes the holes round, up to a common sign: the other
    correction is its negative (see :func:`resolve_sign`).
    """

    score: float
    angular_deg: float
    orbital_deg: float


def _tilt_vector(
    ellipses: list[Ellipse], nail: NailDesign, factor: float
) -> tuple[float, np.ndarray]:
    """(tilt deg, unit rotation axis in the image (the mean major axis, sign-free))."""
    tilts, doubled = [], np.zeros(2)
    for ellipse, hole in zip(ellipses, nail.holes, strict=False):
        tilt = hole_tilt_deg(ellipse.axis_ratio, nail, hole.diameter_mm, factor)
        tilts.append(tilt)
        doubled += tilt * np.array([np.cos(2 * ellipse.angle_rad), np.sin(2 * ellipse.angle_rad)])
    angle = 0.5 * np.arctan2(doubled[1], doubled[0])
    axis = np.array([np.cos(angle), np.sin(angle)])
    if axis[0] + axis[1] < 0:  # one of the two signs, the jump placed at diagonal axes
        axis = -axis
    return float(np.mean(tilts)), axis


def positioning_aid(
    recovery_or_ellipses,
    nail: NailDesign | None = None,
    settings: FrontoparallelSettings | None = None,
) -> PositioningAid:
    """The positioning aid from a :class:`Recovery` (its holes' quality) or from ellipses.

    With ellipses ``nail`` is needed (the hole length and diameter), and ``settings`` give the
    outline's tilt law and the C-arm's rotation signs; with a Recovery its ``aid_*`` quality
    figures are returned.
    """
    if isinstance(recovery_or_ellipses, Recovery):
        q = recovery_or_ellipses.quality
        if "aid_score" not in q:
            raise ValueError(f"the recovery has no positioning aid ({recovery_or_ellipses.reason})")
        return PositioningAid(q["aid_score"], q["aid_angular_deg"], q["aid_orbital_deg"])
    ellipses = list(recovery_or_ellipses)
    if not ellipses or nail is None:
        raise ValueError("positioning_aid needs ellipses and the nail design")
    s = settings or FrontoparallelSettings()
    score = 1.0 - float(np.mean([e.axis_ratio for e in ellipses]))
    tilt, axis = _tilt_vector(ellipses, nail, s.detection.outline_tilt_factor)
    # the correction: rotate by -tilt about the major axis; its image-x part is angular, its
    # image-y part orbital (one of the two signs; the other is the negative)
    about_x, about_y = -tilt * axis[0], -tilt * axis[1]
    return PositioningAid(score, s.angular_sign * about_x, s.orbital_sign * about_y)


def thin_disc_tilt_deg(axis_ratio: float) -> float:
    """``acos(minor / major)``: the tilt a thin disc would need for this ratio (deg)."""
    return float(np.degrees(np.arccos(np.clip(axis_ratio, -1.0, 1.0))))


def resolve_sign(
    first: PositioningAid, moved_by: tuple[float, float], second: PositioningAid
) -> tuple[float, float]:
    """The correction to apply after a trial move, from the aids before and after it.

    ``first`` is the aid of the first shot, ``moved_by = (angular_deg, orbital_deg)`` the trial
    move made since, ``second`` the aid of the shot taken there.  With the tilt t0 = s * c0
    (``c0`` the first aid's correction, s = +-1, the correction is -t0), the second shot's tilt
    magnitude is ``|s * c0 - moved_by|`` under the small-angle linear model; the sign whose
    prediction matches the measured magnitude wins, and the correction from the second shot is
    ``s * c0 - moved_by`` (in the first aid's correction sense).
    """
    c0 = np.array([first.angular_deg, first.orbital_deg])
    move = np.array(moved_by, dtype=np.float64)
    measured = float(np.hypot(second.angular_deg, second.orbital_deg))
    plus = float(np.linalg.norm(c0 - move))
    minus = float(np.linalg.norm(-c0 - move))
    s = 1.0 if abs(plus - measured) <= abs(minus - measured) else -1.0
    remaining = s * c0 - move
    return float(remaining[0]), float(remaining[1])
