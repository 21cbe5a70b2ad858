"""The checks that fitted holes are the holes of one nail of the design (the ``model`` method's
one- and two-shot answers): their axes parallel to within the bend, their spacing the design's,
the fit good, their nail axes alike."""

from __future__ import annotations

import numpy as np

from models.nail import NailDesign
from models.recovery_settings import ModelSettings
from navigation.recovery.result import HoleEstimate

__all__ = ["line_angle_deg", "nail_consistency"]


def line_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (deg, 0-90) between the lines along vectors ``a`` and ``b`` (3,), any length."""
    c = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(c, 1.0))))


def nail_consistency(
    nail: NailDesign,
    estimates: list[HoleEstimate],
    nail_axes: list[np.ndarray],
    worst_chi: float,
    settings: ModelSettings | None = None,
    max_hole_axis_spread_deg: float | None = None,
) -> tuple[dict[str, float], str | None]:
    """The checks that the fitted holes are one nail of this design: their quality figures and
    the first failed check's reason (None: all pass).

    ``nail_axes`` are the fits' nail directions (unit, ``xray``), ``worst_chi`` the largest
    Pearson residual RMS.  In order: the holes' axes within ``max_hole_axis_spread_deg``, their
    spacing within ``max_spacing_error_mm`` of the design's, chi within ``max_chi``, the nail
    axes within ``max_nail_axis_spread_deg``; ``max_hole_axis_spread_deg`` replaces the
    settings' first bound (the two-view fit's own).
    """
    s = settings or ModelSettings()
    max_spread = s.max_hole_axis_spread_deg
    max_spread = max_spread if max_hole_axis_spread_deg is None else max_hole_axis_spread_deg
    zs = [e.axis_xray.direction for e in estimates]
    hole_spread = max(line_angle_deg(a, b) for a in zs for b in zs)
    spread = max(line_angle_deg(a, b) for a in nail_axes for b in nail_axes)
    spacing = _spacing_error_mm(nail, estimates)
    quality = {
        "max_chi": worst_chi,
        "nail_axis_spread_deg": spread,
        "hole_spacing_error_mm": spacing,
        "hole_axis_spread_deg": hole_spread,
    }
    if hole_spread > max_spread:
        reason = (
            f"the holes' axes disagree by {hole_spread:.1f} deg > {max_spread} "
            "(more than the nail can bend between them)"
        )
    elif spacing > s.max_spacing_error_mm:
        reason = (
            f"the fitted holes are {spacing:.1f} mm off the design's spacing: not this nail "
            "(a nail of other size looks like this one at another depth)"
        )
    elif worst_chi > s.max_chi:
        reason = f"the nail model does not fit: chi {worst_chi:.2f} > {s.max_chi}"
    elif spread > s.max_nail_axis_spread_deg:
        reason = f"the holes' nail axes disagree by {spread:.1f} deg > {s.max_nail_axis_spread_deg}"
    else:
        reason = None
    return quality, reason


def _spacing_error_mm(nail: NailDesign, estimates: list[HoleEstimate]) -> float:
    """Largest difference (mm) between the fitted and the design's distances of hole pairs."""
    worst = 0.0
    by_name = {e.name: e.axis_xray.point_mm for e in estimates}
    for i, a in enumerate(nail.holes):
        for b in nail.holes[i + 1 :]:
            design = abs(b.distance_from_tip_mm - a.distance_from_tip_mm)
            fitted = float(np.linalg.norm(by_name[a.name] - by_name[b.name]))
            worst = max(worst, abs(fitted - design))
    return worst
