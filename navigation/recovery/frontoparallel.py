"""Fronto-parallel hole-axis recovery (Yaniv & Joskowicz, seed 001 §3.3).

On the undistorted shot, the nail band and one ellipse per hole come from the detectors of
:mod:`navigation.recovery.detection`.  Pose (fronto-parallel: the projection of the holes is a
similarity): ``z = f d / d_im`` with ``d`` the hole diameter and ``d_im`` the mean ellipse
diameter.  The visible outline of a through-hole is its far (detector-side) rim, which is
magnified least, so ``f d / d_im`` is the depth of that rim; the centre lies the nail's
half-thickness at the rim nearer the source (``HoleEstimate.quality["rim_depth_mm"]`` says by how
much).  Each centre is back-projected at its own z and its axis is the ray through it (the hole
axis is assumed parallel to the ray), directed from the source toward the detector (+z, lateral
at true lateral).

Refusals: the shot's checks, no nail band, fewer holes than the design, a poor ellipse fit (RMS
residual over ``max_residual_px``), and holes too elliptic for the fronto-parallel assumption
(axis ratio under ``min_axis_ratio``, the paper's test) or a hole whose outline says it is
tilted from its ray by more than ``max_tilt_deg`` (the axis is taken on the ray, so the tilt is
the answer's error; the paper's ratio of 0.9 lets 5 deg through, and guidance needs 1 deg): then
the positioning aid (:mod:`navigation.recovery.positioning_aid`, its figures in the refusal's
quality) says how to turn the C-arm instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from models.nail import NailDesign
from models.recovery_settings import FrontoparallelSettings, ShotChecks
from navigation.geometry import Axis
from navigation.recovery.detection import detect_holes, hole_tilt_deg
from navigation.recovery.ellipse import Ellipse
from navigation.recovery.imaging import ImagingSetup, undistorted
from navigation.recovery.positioning_aid import positioning_aid
from navigation.recovery.recoverer import check_design, run_guarded
from navigation.recovery.result import HoleEstimate, Recovery

__all__ = ["METHOD", "FrontoparallelRecoverer"]

METHOD = "frontoparallel"


def _rim_offset_mm(nail: NailDesign, diameter_mm: float) -> float:
    """Depth from the hole centre to its far rim, averaged over the outline (mm)."""
    r_nail, r_hole = nail.diameter_mm / 2, diameter_mm / 2
    along = r_nail  # outline points along the nail: the rim at the full radius
    across = np.sqrt(max(r_nail**2 - r_hole**2, 0.0))  # across: the nail surface curves in
    return float((along + across) / 2)


@dataclass(frozen=True)
class FrontoparallelRecoverer:
    """Each distal hole's axis from one nearly fronto-parallel lateral shot, or a refusal."""

    nail: NailDesign
    settings: FrontoparallelSettings = field(default_factory=FrontoparallelSettings)
    checks: ShotChecks = field(default_factory=ShotChecks)
    method: str = METHOD

    def __post_init__(self) -> None:
        check_design(self.nail)

    def recover(self, image: np.ndarray, imaging: ImagingSetup) -> Recovery:
        """Each distal hole's axis in ``xray`` (mm), or a refusal with the aid's figures."""
        K = np.asarray(imaging.K, dtype=np.float64)

        def solve() -> Recovery:
            values = undistorted(image, K, imaging.distortion)
            band, ellipses = detect_holes(values, K, self.nail, self.settings.detection)
            return self._from_ellipses(K, band.width_px, ellipses)

        return run_guarded(self.method, image, imaging, self.checks, solve)

    def _from_ellipses(self, K: np.ndarray, band_width_px: float, ellipses: list[Ellipse]):
        s, nail = self.settings, self.nail
        ratios = [e.axis_ratio for e in ellipses]
        residuals = [e.residual_px for e in ellipses]
        quality = {
            "band_width_px": band_width_px,
            "min_axis_ratio": float(min(ratios)),
            "max_residual_px": float(max(residuals)),
        }
        aid = positioning_aid(ellipses, nail, s)
        quality |= {"aid_score": aid.score, "aid_angular_deg": aid.angular_deg}
        quality |= {"aid_orbital_deg": aid.orbital_deg}
        if max(residuals) > s.max_residual_px:
            return Recovery.refused(
                self.method,
                f"hole ellipse fit residual {max(residuals):.2f} px > {s.max_residual_px}",
                **quality,
            )
        if min(ratios) < s.min_axis_ratio:
            return Recovery.refused(
                self.method,
                f"holes too elliptic for the fronto-parallel assumption (axis ratio "
                f"{min(ratios):.3f} < {s.min_axis_ratio}): turn the C-arm by the positioning "
                f"aid (angular {aid.angular_deg:+.1f} deg, orbital {aid.orbital_deg:+.1f} deg, "
                "sign to be confirmed by a second shot)",
                **quality,
            )
        holes = tuple(
            self._hole(K, hole.name, hole.diameter_mm, ellipse)
            for hole, ellipse in zip(nail.holes, ellipses, strict=True)
        )
        tilted = max(holes, key=lambda h: h.quality["tilt_deg"])
        quality["max_tilt_deg"] = tilted.quality["tilt_deg"]
        if tilted.quality["tilt_deg"] > s.max_tilt_deg:
            return Recovery.refused(
                self.method,
                f"hole {tilted.name}'s outline says it is tilted {tilted.quality['tilt_deg']:.1f} "
                f"deg from its ray > {s.max_tilt_deg} (the method takes the axis on the ray): "
                f"turn the C-arm by the positioning aid (angular {aid.angular_deg:+.1f} deg, "
                f"orbital {aid.orbital_deg:+.1f} deg, sign to be confirmed by a second shot)",
                **quality,
            )
        return Recovery(self.method, "ok", holes, None, quality)

    def _hole(self, K: np.ndarray, name: str, diameter_mm: float, ellipse: Ellipse):
        """One hole's axis: the ray through the ellipse's centre, at the rim's depth less the
        rim's offset from the centre."""
        nail = self.nail
        f = float(K[0, 0] + K[1, 1]) / 2
        rim = f * diameter_mm / ellipse.mean_diameter_px  # z = f d / d_im: the far rim
        ray = np.linalg.inv(K) @ np.array([*ellipse.centre_px, 1.0])
        z = rim - _rim_offset_mm(nail, diameter_mm)
        point = ray / ray[2] * z
        factor = self.settings.detection.outline_tilt_factor
        quality = {
            "axis_ratio": ellipse.axis_ratio,
            "residual_px": ellipse.residual_px,
            "centre_u_px": ellipse.centre_px[0],
            "centre_v_px": ellipse.centre_px[1],
            "diameter_px": ellipse.mean_diameter_px,
            "depth_mm": z,
            "rim_depth_mm": rim,
            "tilt_deg": hole_tilt_deg(ellipse.axis_ratio, nail, diameter_mm, factor),
        }
        return HoleEstimate(name, Axis(point, ray / np.linalg.norm(ray)), quality)
