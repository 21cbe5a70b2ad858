"""Model-based recovery from two tracked shots (issue 5): one pose per hole fitted to both views
at once.

The second shot comes from another C-arm angle; its pose relative to the first,
``xray2_from_xray1`` (4, 4, mm), is known through the tracker (the C-arm marker tracked at both
exposures: ``inv(tracker_from_xray2) @ tracker_from_xray1``).  Each shot is first fitted alone
(:func:`navigation.recovery.model.fit_holes`, without its refusals); each hole's joint
fit (:func:`navigation.recovery.multiview.fit_piece_views`) then starts from both single-shot
answers (the second mapped into ``xray1``) and keeps the lower deviance.  A tilt and its mirror
look alike in one view but not in two, so there is no sign margin to check; a pitch of the hole
along the nail, the single shot's weak direction, is seen edge-on from the other angle.

The answer is in the first shot's ``xray`` frame.  Quality: per hole ``chi_1``, ``chi_2``,
``starts_deg`` (angle between the two single-shot answers) and ``moved_mm``; refusals: either
shot's :func:`check_shot` or detection failures, a poor fit in either view (``max_chi``), the
holes' nail axes, hole axes or spacing off as in the one-shot method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from navigation.geometry import Axis, invert
from navigation.recovery.consistency import line_angle_deg, nail_consistency
from navigation.recovery.imaging import ImagingSetup
from navigation.recovery.model import (
    HoleFits,
    ModelRecoverer,
    measured_blur,
)
from navigation.recovery.multiview import View, fit_piece_views
from navigation.recovery.piecefit import PieceModel, extra_names
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot

__all__ = ["TwoShotRecoverer", "recover_two_shots"]


def _single(recoverer: ModelRecoverer, image: np.ndarray, imaging: ImagingSetup) -> HoleFits:
    """One shot's fits (the one-shot method's, without its refusals)."""
    check_shot(image, imaging.size_px, recoverer.checks)
    return recoverer.fit_shot(image, imaging)[0]


def recover_two_shots(
    recoverer: ModelRecoverer,
    image: np.ndarray,
    imaging: ImagingSetup,
    image2: np.ndarray,
    imaging2: ImagingSetup,
    xray2_from_xray1: npt.ArrayLike,
) -> Recovery:
    """Each distal hole's axis in the first shot's ``xray`` frame from two tracked shots.

    Parameters
    ----------
    recoverer : ModelRecoverer
        The one-shot method: its nail design (never the deformation), settings and checks.
    image, image2 : (H, W) uint16
        The two shots.
    imaging, imaging2 : ImagingSetup
        Their calibration (the same C-arm gives the same one unless it flexes).
    xray2_from_xray1 : (4, 4)
        The second shot's ``xray`` frame from the first's, mm, through the tracker.
    """
    nail, s = recoverer.nail, recoverer.settings
    x21 = np.asarray(xray2_from_xray1, dtype=np.float64)
    x12 = invert(x21)
    try:
        first = _single(recoverer, image, imaging)
        second = _single(recoverer, image2, imaging2)
    except RecoveryRefused as refusal:
        return Recovery.refused(recoverer.method, str(refusal))
    sigma = measured_blur(imaging)
    mu_index = extra_names().index("mu")
    estimates, worst, nail_axes = [], 0.0, []
    pairs = zip(nail.holes, first.fits, second.fits, first.rois, second.rois, strict=True)
    for hole, f1, f2, roi1, roi2 in pairs:
        mu = float(f1.extras[mu_index])  # the first shot's fitted attenuation: the start
        piece = PieceModel(nail.diameter_mm / 2, s.segment_half_mm, hole.diameter_mm / 2, mu, sigma)
        views = [View(roi1, np.eye(4)), View(roi2, x21)]
        starts = [f1.xray_from_hole, x12 @ f2.xray_from_hole]
        best = min(
            (fit_piece_views(views, st, piece, s.fit) for st in starts), key=lambda f: f.cost
        )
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
                    "starts_deg": line_angle_deg(starts[0][:3, 2], starts[1][:3, 2]),
                    "moved_mm": float(np.linalg.norm(point - f1.xray_from_hole[:3, 3])),
                    "depth_mm": float(point[2]),
                },
            )
        )
    spread = s.two_shot_max_hole_axis_spread_deg
    quality, reason = nail_consistency(nail, estimates, nail_axes, worst, s, spread)
    quality["shots"] = 2.0
    if reason is not None:
        return Recovery.refused(recoverer.method, reason, **quality)
    return Recovery(recoverer.method, "ok", tuple(estimates), quality=quality)


@dataclass(frozen=True)
class TwoShotRecoverer:
    """The ``model`` method with its two-view mode: one shot as :class:`ModelRecoverer`, two
    tracked shots through :func:`recover_two_shots`."""

    one_shot: ModelRecoverer

    @property
    def method(self) -> str:
        return self.one_shot.method

    def recover(self, image: np.ndarray, imaging: ImagingSetup) -> Recovery:
        """One shot's answer (:meth:`ModelRecoverer.recover`)."""
        return self.one_shot.recover(image, imaging)

    def recover_pair(
        self,
        image: np.ndarray,
        imaging: ImagingSetup,
        image2: np.ndarray,
        imaging2: ImagingSetup,
        xray2_from_xray1: np.ndarray,
    ) -> Recovery:
        """Both shots' answer in the first shot's ``xray`` frame."""
        return recover_two_shots(self.one_shot, image, imaging, image2, imaging2, xray2_from_xray1)
