"""Model-based hole-axis recovery ("ours", issue 5): 2D/3D intensity registration of the nail.

One shot, no fronto-parallel view needed.  Per distal hole, a short straight piece of the nail
design (a cylinder of the nail's diameter, ``segment_half_mm`` either side of the hole, minus the
hole's cylinder) is posed in 6-DOF in the ``xray`` frame; each hole gets its own piece, so the
nail's bend (an arc of a few mm over 200 mm) does not misfit.  In a region of interest around the
hole (``roi_along_mm`` along the nail, the nail's width plus ``roi_margin_mm`` across) the
expected grey levels are

    m(u, v) = exp(P(u, v)) * (a + (1 - a) G_sigma * exp(-A(L_material) - k_c L_canal))

with the exact ray lengths of :mod:`navigation.recovery.projection` (which agrees with the
renderer's ``models.raycast``), ``A(L) = mu L / (1 + h_mu L)`` the nail's term (its attenuation
at the rim less the marrow's it displaces, and its hardening), ``a`` the additive scatter and
glare level under the region, ``P`` a smooth background (log grey levels: cubic B-splines along
the nail times a polynomial across), ``G_sigma`` a Gaussian blur, all fitted per hole: navigation
is told no physics (issue 15); the attenuation starts from the band's darkness on the shot
(:mod:`navigation.recovery.attenuation`), the blur from the one calibration measured
(``ImagingSetup.blur_sigma_px``).  And a *canal* term: the reamed medullary canal
around the nail (radius ``r_c``, a prior of 0.5 +- 0.5 mm beyond the nail's) whose filling may
differ from the bone beyond it by ``k_c`` (both fitted): its edge, half a millimetre outside the
nail's, would otherwise bias the nail's apparent width and with it the depth.  The fit
maximises the Poisson likelihood of the grey levels (the gain from the shot's own noise), by
Levenberg-Marquardt / Fisher scoring with the exact Jacobian
(:mod:`navigation.recovery.piecefit`).

Initialisation: the fronto-parallel detectors (:func:`navigation.recovery.detection.
detect_holes`): the band's width gives the depth, the two hole centres the nail's direction, each
ellipse's ratio the tilt of the hole from its ray; the depth is then taken from a short scan
along the ray (the apparent width puts it a few per cent deep).  A tilt and its mirror (about the
hole centre) give the same picture up to perspective (the near rim is magnified about 2 % more
than the far one), so both are fitted and the one with the lower cost is kept; ``sign_margin`` is
their cost difference in deviance units (noise variances).  The search over starts, coarse to
fine, is :mod:`navigation.recovery.candidates`.

Quality per hole: ``chi`` (Pearson residual RMS, the noise level estimated from the shot's own
neighbouring-pixel differences: about 1 for a good fit), ``sign_margin``, ``tilt_deg`` (from the
ray), ``depth_mm``, ``moved_mm`` (fit vs initial centre), ``n_px``.  Refusals: the shot's checks,
no measured blur, no band or holes, a ROI leaving the shot, the checks of
:func:`navigation.recovery.consistency.nail_consistency`, an unresolved mirror ambiguity
(``min_sign_margin``), a fit that moved off the detected hole (``max_move_mm``) and a shot
blurred far past the calibrated blur (``max_blur_excess_px``: motion or defocus).  The
thresholds are :class:`models.recovery_settings.ModelSettings`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from models.nail import NailDesign
from models.recovery_settings import ModelSettings, ShotChecks
from navigation.geometry import Axis
from navigation.recovery import poisson, projection
from navigation.recovery.attenuation import start_attenuation_per_mm
from navigation.recovery.candidates import HoleView, choose_jointly, hole_candidates, in_parallel
from navigation.recovery.consistency import line_angle_deg, nail_consistency
from navigation.recovery.detection import NailBand, detect_holes, hole_tilt_deg
from navigation.recovery.ellipse import Ellipse
from navigation.recovery.imaging import ImagingSetup, undistorted
from navigation.recovery.piecefit import PieceFit, Roi, extra_names
from navigation.recovery.recoverer import check_design, run_guarded
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused

__all__ = [
    "METHOD",
    "HoleFits",
    "ModelRecoverer",
    "binned",
    "fit_holes",
    "measured_blur",
    "warm_up",
]

METHOD = "model"


def warm_up() -> None:
    """Load the method's compiled kernels (the ray lengths, the Poisson terms) now: a first call
    holds Python's lock while it loads, e.g. while a robot's heartbeat thread must run."""
    projection.warm_up()
    poisson.warm_up()


def measured_blur(imaging: ImagingSetup) -> float:
    """The calibrated detector blur (px), or a refusal when calibration did not measure it."""
    sigma = imaging.blur_sigma_px
    if sigma is None or not np.isfinite(sigma) or sigma < 0.0:
        raise RecoveryRefused(
            f"the imaging set-up has no measured detector blur ({sigma}): calibrate the C-arm"
        )
    return float(sigma)


def binned(values: np.ndarray, K: np.ndarray, b: int) -> tuple[np.ndarray, np.ndarray]:
    """The shot (H, W) summed over ``b`` x ``b`` pixels (still Poisson quanta times the gain)
    and its intrinsics (3, 3) in px of the binned grid.  The blur there is the ROI's to convert
    (:meth:`navigation.recovery.piecefit.Roi.blur_here_px`)."""
    h, w = values.shape[0] // b * b, values.shape[1] // b * b
    # OpenCV's area resampling is the block mean (exact for an integer factor), times b^2
    block_mean = cv2.resize(
        values[:h, :w].astype(np.float32), (w // b, h // b), interpolation=cv2.INTER_AREA
    )
    coarse = block_mean.astype(np.float64) * (b * b)
    K_coarse = K.copy()
    K_coarse[:2] /= b
    K_coarse[:2, 2] = (K[:2, 2] - (b - 1) / 2) / b
    return coarse, K_coarse


@dataclass(frozen=True)
class ModelRecoverer:
    """The model-based method for one nail design (see the module docstring)."""

    nail: NailDesign
    settings: ModelSettings = field(default_factory=ModelSettings)
    checks: ShotChecks = field(default_factory=ShotChecks)
    method: str = METHOD

    def __post_init__(self) -> None:
        check_design(self.nail)

    def recover(
        self,
        image: np.ndarray,
        imaging: ImagingSetup,
        *,
        initial: dict[str, np.ndarray] | None = None,
    ) -> Recovery:
        """Each distal hole's axis in ``xray`` from one shot by fitting the nail design, or a
        refusal.

        ``initial`` optionally maps hole names to a starting ``xray_from_hole`` (4, 4) (e.g. the
        previous shot's answer moved by the tracked C-arm); missing holes start from the
        detectors, and a given start is fitted alone (no mirror candidate).
        """
        return run_guarded(
            self.method,
            image,
            imaging,
            self.checks,
            lambda: self._checked(*self.fit_shot(image, imaging, initial)),
        )

    def fit_shot(
        self,
        image: np.ndarray,
        imaging: ImagingSetup,
        initial: dict[str, np.ndarray] | None = None,
    ) -> tuple[HoleFits, NailBand]:
        """Every hole's fit on a checked shot (undistorted, the holes detected, the pieces
        fitted with the calibrated blur) and the detected nail band; no consistency refusal is
        decided here (:meth:`recover` does, the two-shot fit its own)."""
        K = np.asarray(imaging.K, dtype=np.float64)
        sigma = measured_blur(imaging)
        values = undistorted(image, K, imaging.distortion)
        band, ellipses = detect_holes(values, K, self.nail, self.settings.detection)
        fits = fit_holes(values, K, self.nail, band, ellipses, initial or {}, sigma, self.settings)
        return fits, band

    def _checked(self, holes: HoleFits, band: NailBand) -> Recovery:
        s = self.settings
        nail_axes = [f.xray_from_hole[:3, 0] for f in holes.fits]
        quality, reason = nail_consistency(
            self.nail, holes.estimates, nail_axes, holes.worst_chi, s
        )
        quality["band_width_px"] = band.width_px
        if reason is not None:
            return Recovery.refused(self.method, reason, **quality)
        for est in holes.estimates:
            if est.quality["sign_margin"] < s.min_sign_margin:
                reason = (
                    f"hole {est.name}: tilt sign unresolved (mirror cost margin "
                    f"{est.quality['sign_margin']:.1f} < {s.min_sign_margin})"
                )
            elif est.quality["moved_mm"] > s.max_move_mm:
                reason = (
                    f"hole {est.name}: the fit moved {est.quality['moved_mm']:.1f} mm from the "
                    "detected hole"
                )
            elif est.quality["blur_px"] - holes.blur_px > s.max_blur_excess_px:
                reason = (
                    f"hole {est.name}: the shot is blurred {est.quality['blur_px']:.1f} px where "
                    f"the calibration measured {holes.blur_px:.1f} px (motion or defocus)"
                )
            if reason is not None:
                return Recovery.refused(self.method, reason, **quality)
        return Recovery(self.method, "ok", tuple(holes.estimates), quality=quality)


def _back_project_direction(K_inv, centre_px, step_px, depth):
    a = K_inv @ np.r_[centre_px, 1.0]
    b = K_inv @ np.r_[centre_px + step_px, 1.0]
    return b / b[2] * depth - a / a[2] * depth


def _frame(z_axis: np.ndarray, x_hint: np.ndarray, centre: np.ndarray) -> np.ndarray:
    z = z_axis / np.linalg.norm(z_axis)
    x = x_hint - z * (x_hint @ z)
    x /= np.linalg.norm(x)
    frame = np.eye(4)
    frame[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    frame[:3, 3] = centre
    return frame


def _along_direction(band: NailBand, centres: list[np.ndarray]) -> np.ndarray:
    along = band.direction.copy()
    if len(centres) >= 2:
        along = centres[-1] - centres[0]  # toward proximal
    elif np.dot(along, centres[0] - np.mean(band.extent_px) * band.direction) < 0:
        along = -along
    return along / np.linalg.norm(along)


@dataclass(frozen=True)
class _Shot:
    """The undistorted shot and its binned copy, with their intrinsics."""

    values: np.ndarray
    K: np.ndarray
    coarse: np.ndarray
    K_coarse: np.ndarray


def _hole_view(
    shot: _Shot,
    nail: NailDesign,
    band: NailBand,
    hole,
    ellipse: Ellipse,
    c_px: np.ndarray,
    along: np.ndarray,
    initial: dict[str, np.ndarray],
    s: ModelSettings,
) -> HoleView:
    """One hole's regions of interest and starts: at the depth the band's width gives, the
    tilt of the ellipse's ratio and its mirror (or the given start)."""
    K = shot.K
    f = float(K[0, 0] + K[1, 1]) / 2
    K_inv = np.linalg.inv(K)
    width = float(band.width_at(np.array([float(c_px @ band.direction)]))[0])
    depth = f * nail.diameter_mm / max(width, 1.0)
    ray = K_inv @ np.r_[c_px, 1.0]
    centre = ray / ray[2] * depth
    ray = ray / np.linalg.norm(ray)
    x_hint = _back_project_direction(K_inv, c_px, along, depth)
    scale = f / depth  # px per mm at the nail
    half_along = s.roi_along_mm * scale
    half_across = (nail.diameter_mm / 2 + s.roi_margin_mm) * scale
    roi = Roi(shot.values, K, c_px, along, half_along, half_across, s.fit)
    b = s.coarse_bin
    roi_coarse = Roi(
        shot.coarse,
        shot.K_coarse,
        (c_px - (b - 1) / 2) / b,
        along,
        half_along / b,
        half_across / b,
        s.fit,
        bin_px=b,
    )
    if hole.name in initial:
        starts = [np.asarray(initial[hole.name], dtype=np.float64)]
    else:
        factor = s.detection.outline_tilt_factor
        tilt = np.radians(hole_tilt_deg(ellipse.axis_ratio, nail, hole.diameter_mm, factor))
        lean = _back_project_direction(K_inv, c_px, ellipse.minor_direction, depth)
        lean -= ray * (lean @ ray)
        lean /= np.linalg.norm(lean)
        starts = [
            _frame(ray + sign * np.tan(max(tilt, np.radians(1.0))) * lean, x_hint, centre)
            for sign in (1.0, -1.0)
        ]
    return HoleView(roi, roi_coarse, centre, ray, starts)


@dataclass(frozen=True)
class HoleFits:
    """Each hole's chosen fit: its estimate (axis in ``xray`` and quality), the fit itself, its
    region of interest, and the worst Pearson residual RMS of the chosen fits."""

    estimates: list[HoleEstimate]
    fits: list[PieceFit]
    rois: list[Roi]
    worst_chi: float
    blur_px: float  # the calibrated blur the fits started from, px


def fit_holes(
    values: np.ndarray,
    K: np.ndarray,
    nail: NailDesign,
    band: NailBand,
    ellipses: list[Ellipse],
    initial: dict[str, np.ndarray],
    sigma: float,
    settings: ModelSettings,
) -> HoleFits:
    """Every design hole's nail piece fitted to the undistorted shot ``values`` (counts) from the
    detected ``band`` and ``ellipses``, with the detector blur ``sigma`` (px); no refusal is
    decided here beyond a region leaving the shot."""
    s = settings
    mu = start_attenuation_per_mm(values, band, nail)
    centres = [np.array(e.centre_px, dtype=np.float64) for e in ellipses]
    along = _along_direction(band, centres)
    coarse, K_coarse = binned(values, K, s.coarse_bin)
    shot = _Shot(values, K, coarse, K_coarse)
    views = in_parallel(
        [
            lambda h=hole, e=ellipse, c=c_px: _hole_view(
                shot, nail, band, h, e, c, along, initial, s
            )
            for hole, ellipse, c_px in zip(nail.holes, ellipses, centres, strict=True)
        ],
        s.fit_threads,
    )
    candidates = hole_candidates(views, nail, mu, sigma, s, bool(initial))
    chosen, margins = choose_jointly(candidates, s)
    estimates = [
        _estimate(hole.name, view, best, margin)
        for hole, view, best, margin in zip(nail.holes, views, chosen, margins, strict=True)
    ]
    worst = max([0.0, *(best.chi for best in chosen)])
    return HoleFits(estimates, list(chosen), [view.roi for view in views], worst, sigma)


def _estimate(name: str, view: HoleView, best: PieceFit, margin: float) -> HoleEstimate:
    """The hole's axis (directed from the source toward the detector) and quality figures."""
    frame = best.xray_from_hole
    point, direction = frame[:3, 3], frame[:3, 2]
    if direction[2] < 0:
        direction = -direction
    offset = point - view.centre
    moved = float(np.linalg.norm(offset - view.ray * (offset @ view.ray)))
    axis_sd_deg, position_sd_mm = axis_spread(best.pose_covariance, direction)
    return HoleEstimate(
        name,
        Axis(point, direction),
        {
            "chi": best.chi,
            "sign_margin": float(margin),
            "tilt_deg": line_angle_deg(direction, point),
            "depth_mm": float(point[2]),
            "moved_mm": moved,
            "n_px": float(best.n_px),
            "noise_sqrt_counts": view.roi.noise,
            "blur_px": float(best.extras[extra_names().index("s_b")]),
            "axis_sd_deg": axis_sd_deg,
            "position_sd_mm": position_sd_mm,
        },
    )


def axis_spread(pose_covariance: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """(deg, mm) the fit's 1-sd spread of a hole's axis direction and of its centre across the
    axis, from the pose's covariance (6, 6; ``tau`` mm, ``omega`` rad) and the axis's unit
    ``direction`` (3,): the root of the covariance's trace across the axis."""
    across = np.eye(3) - np.outer(direction, direction)
    rotation = float(np.trace(across @ pose_covariance[3:, 3:] @ across))
    shift = float(np.trace(across @ pose_covariance[:3, :3] @ across))
    return float(np.degrees(np.sqrt(max(rotation, 0.0)))), float(np.sqrt(max(shift, 0.0)))
