"""Model-based recovery from two tracked shots (issue 5, ``--shots 2``): one pose per hole fitted
to both views at once.

The second shot comes from another C-arm angle; its pose relative to the first,
``xray2_from_xray1`` (4, 4, mm), is known through the tracker (the C-arm marker tracked at both
exposures: ``inv(tracker_from_xray2) @ tracker_from_xray1``).  Each shot is first fitted alone
(:func:`navigation.recovery.model.recover_model`'s fits, without its refusals); each hole's joint
fit (:func:`navigation.recovery.multiview.fit_piece_views`) then starts from both single-shot
answers (the second mapped into ``xray1``) and keeps the lower deviance.  A tilt and its mirror
look alike in one view but not in two, so there is no sign margin to check; a pitch of the hole
along the nail, the single shot's weak direction, is seen edge-on from the other angle.

The answer is in the first shot's ``xray`` frame.  Quality: per hole ``chi_1``, ``chi_2``,
``starts_deg`` (angle between the two single-shot answers) and ``moved_mm``; refusals: either
shot's :func:`check_shot` or detection failures, a poor fit in either view (``MAX_CHI``), the
holes' nail axes, hole axes or spacing off as in the one-shot method.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from models.nail import NailDesign
from navigation.calibration.distortion import Distortion
from navigation.geometry import Axis, invert
from navigation.recovery.frontoparallel import _undistort, detect_holes
from navigation.recovery.model import (
    BLUR_SIGMA_PX,
    SEGMENT_HALF_MM,
    _angle_deg,
    _fit_all,
    _mu_effective,
    nail_consistency,
)
from navigation.recovery.multiview import View, fit_piece_views
from navigation.recovery.piecefit import PieceModel
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot

__all__ = ["METHOD", "recover_model_two_shots"]

METHOD = "model"


def _single(image, K, nail, distortion, sigma, size_px):
    shape = getattr(image, "shape", (0, 0))
    check_shot(image, size_px or ((shape[-1], shape[0]) if len(shape) == 2 else (0, 0)))
    band, ellipses = detect_holes(image, K, distortion, nail)
    values = _undistort(image, K, distortion)
    _, _, fits, rois = _fit_all(values, K, nail, band, ellipses, {}, sigma)
    return fits, rois


def recover_model_two_shots(
    image: np.ndarray,
    K: npt.ArrayLike,
    nail: NailDesign,
    image2: np.ndarray,
    K2: npt.ArrayLike,
    xray2_from_xray1: npt.ArrayLike,
    *,
    distortion: Distortion | None = None,
    distortion2: Distortion | None = None,
    blur_sigma_px: float = BLUR_SIGMA_PX,
    size_px: tuple[int, int] | None = None,
) -> Recovery:
    """Each distal hole's axis in the first shot's ``xray`` frame from two tracked shots.

    Parameters
    ----------
    image, image2 : (H, W) uint16
        The two shots.
    K, K2 : (3, 3)
        Their intrinsics (px); the same C-arm gives the same ``K`` unless it flexes.
    nail : NailDesign
        The design (never the deformation).
    xray2_from_xray1 : (4, 4)
        The second shot's ``xray`` frame from the first's, mm, through the tracker.
    distortion, distortion2 : Distortion or None
        The shots' distortion (None: undistorted).
    blur_sigma_px, size_px
        As :func:`navigation.recovery.model.recover_model`.
    """
    if not isinstance(nail, NailDesign):
        raise TypeError(f"nail: expected a NailDesign, got {type(nail).__name__}")
    K = np.asarray(K, dtype=np.float64)
    K2 = np.asarray(K2, dtype=np.float64)
    x21 = np.asarray(xray2_from_xray1, dtype=np.float64)
    x12 = invert(x21)
    try:
        fits1, rois1 = _single(image, K, nail, distortion, blur_sigma_px, size_px)
        fits2, rois2 = _single(image2, K2, nail, distortion2, blur_sigma_px, size_px)
    except RecoveryRefused as refusal:
        return Recovery.refused(METHOD, str(refusal))
    mu = _mu_effective(nail)
    estimates, worst, nail_axes = [], 0.0, []
    for hole, f1, f2, roi1, roi2 in zip(nail.holes, fits1, fits2, rois1, rois2, strict=True):
        piece = PieceModel(
            nail.diameter_mm / 2, SEGMENT_HALF_MM, hole.diameter_mm / 2, mu, blur_sigma_px
        )
        views = [View(roi1, np.eye(4)), View(roi2, x21)]
        starts = [f1.xray_from_hole, x12 @ f2.xray_from_hole]
        best = min((fit_piece_views(views, s, piece) for s in starts), key=lambda f: f.cost)
        frame = best.xray1_from_hole
        point, direction = frame[:3, 3], frame[:3, 2]
        direction = direction if direction[2] >= 0 else -direction
        worst = max(worst, *best.chis)
        nail_axes.append(frame[:3, 0])
        estimates.append(
            HoleEstimate(
                hole.name,
                Axis(point, direction),
                {
                    "chi_1": best.chis[0],
                    "chi_2": best.chis[1],
                    "starts_deg": _angle_deg(starts[0][:3, 2], starts[1][:3, 2]),
                    "moved_mm": float(np.linalg.norm(point - f1.xray_from_hole[:3, 3])),
                    "depth_mm": float(point[2]),
                },
            )
        )
    quality, reason = nail_consistency(nail, estimates, nail_axes, worst)
    quality["shots"] = 2.0
    if reason is not None:
        return Recovery.refused(METHOD, reason, **quality)
    return Recovery(METHOD, "ok", tuple(estimates), quality=quality)
