"""Model-based hole-axis recovery ("ours", issue 5): 2D/3D intensity registration of the nail.

One shot, no fronto-parallel view needed.  Per distal hole, a short straight piece of the nail
design (a cylinder of the nail's diameter, ``SEGMENT_HALF_MM`` either side of the hole, minus the
hole's cylinder) is posed in 6-DOF in the ``xray`` frame; each hole gets its own piece, so the
nail's bend (an arc of a few mm over 200 mm) does not misfit.  In a region of interest around the
hole (``ROI_ALONG_MM`` along the nail, the nail's width plus ``ROI_MARGIN_MM`` across) the expected
grey levels are

    m(u, v) = exp(P(u, v)) * G_sigma * exp(-mu L_material - k_t (L_tunnel - L_hole))

with the exact ray lengths of :mod:`navigation.recovery.projection` (which agrees with the
renderer's ``models.raycast``), ``mu`` the nail material's attenuation less that of the marrow it
displaces, ``P`` a quadratic background (log grey levels) fitted jointly, ``G_sigma`` the
detector's Gaussian blur (``blur_sigma_px``) and a *tunnel* term: along the hole's line of sight
beyond the nail (half-length ``h_t``) the filling may differ from the bone around it by ``k_t``
(both fitted; in the twin the hole's cut runs 11 mm either side of the hole centre, through the
bone).  The fit maximises the Poisson likelihood of the grey levels (the gain from the shot's
own noise), by Levenberg-Marquardt / Fisher scoring with the exact Jacobian
(:mod:`navigation.recovery.piecefit`); least squares on square-root counts, the first version's
choice, is biased in the nearly black nail (a fraction of a quantum per pixel).

Initialisation: the fronto-parallel detectors (:func:`navigation.recovery.frontoparallel.
detect_holes`): the band's width gives the depth, the two hole centres the nail's direction, each
ellipse's ratio the tilt of the hole from its ray.  A tilt and its mirror (about the hole centre)
give the same picture up to perspective (the near rim is magnified about 2 % more than the far
one), so both are fitted and the one with the lower cost is kept; ``sign_margin`` is their cost
difference in deviance units (noise variances).

Quality per hole: ``chi`` (Pearson residual RMS, the noise level estimated from the shot's own
neighbouring-pixel differences: about 1 for a good fit), ``sign_margin``, ``tilt_deg`` (from the
ray), ``depth_mm``, ``moved_mm`` (fit vs initial centre), ``n_px``.  Refusals: the
:func:`check_shot` failures, no band or holes, a ROI leaving the shot, a failed or poor fit
(``chi > MAX_CHI``), an unresolved mirror ambiguity, the holes' fitted nail axes disagreeing
by more than ``MAX_NAIL_AXIS_SPREAD_DEG`` and the fitted holes' spacing off the design's by more
than ``MAX_SPACING_ERROR_MM`` (a nail of another size), and the holes' own axes disagreeing by
more than ``MAX_HOLE_AXIS_SPREAD_DEG`` (more than the nail bends between them).

The shot must be undistorted (or ``distortion`` given, for which the detector step undistorts).
"""

from __future__ import annotations

import contextlib

import numpy as np
import numpy.typing as npt

from models.materials import load_attenuation_table
from models.nail import NailDesign
from navigation.calibration.distortion import Distortion
from navigation.geometry import Axis
from navigation.recovery.frontoparallel import _undistort, detect_holes, hole_tilt_deg
from navigation.recovery.piecefit import PieceFit, PieceModel, Roi, fit_piece
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot

__all__ = ["METHOD", "fit_hole", "recover_model"]

METHOD = "model"
ROI_ALONG_MM = 9.0  # ROI half-length along the nail (the tip is 15 mm from the first hole)
ROI_MARGIN_MM = 2.0  # ROI beyond the nail's contour, each side
SEGMENT_HALF_MM = 20.0  # the straight nail piece modelled around each hole
BLUR_SIGMA_PX = 1.0  # focal spot and detector blur of the calibrated C-arm (about 0.99 px)
BACKGROUND_DEGREE = 2
MAX_CHI = 1.6  # Pearson residual RMS
MIN_SIGN_MARGIN = 25.0  # cost difference (noise variances) needed to pick one of two mirrors
SAME_AXIS_DEG = 0.3  # mirror candidates closer than this are one answer
MAX_NAIL_AXIS_SPREAD_DEG = 3.0
MAX_MOVE_MM = 3.0  # fitted centre from the detected one, across the ray
# the fitted hole centres' distance against the design's: a nail of another size (9 mm for
# 11 mm) fits as this design at another depth, its holes as far off as the depths differ
MAX_SPACING_ERROR_MM = 1.5
# the holes' axes of one nail: its bend between two holes 30 mm apart turns them by about 0.4 deg
# (Krettek's lateral -4.5 mm over 200 mm), 1.1 deg at 2.4 standard deviations (about 1 % of
# nails refused for their bend alone).  Set after the 200-shot sweep's one false positive (a
# distal_2 axis 1.07 deg off, the holes 1.17 deg apart); validated on a fresh seed.
MAX_HOLE_AXIS_SPREAD_DEG = 1.1


def _mu_effective(nail: NailDesign) -> float:
    table = load_attenuation_table()
    mu = table.mu_per_mm(nail.material)
    with contextlib.suppress(KeyError, ValueError):
        mu -= table.mu_per_mm("marrow")  # the nail and its holes displace / hold marrow
    return float(mu)


def fit_hole(
    roi: Roi,
    start: np.ndarray,
    nail: NailDesign,
    hole_r: float,
    mu: float,
    sigma: float = BLUR_SIGMA_PX,
) -> PieceFit:
    """Least-squares pose (and background) of one hole's nail piece from ``start`` (4, 4)."""
    piece = PieceModel(nail.diameter_mm / 2, SEGMENT_HALF_MM, hole_r, mu, sigma)
    return fit_piece(roi, start, piece)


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


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(c, 1.0))))


def recover_model(
    image: np.ndarray,
    K: npt.ArrayLike,
    nail: NailDesign,
    *,
    initial: dict[str, np.ndarray] | None = None,
    distortion: Distortion | None = None,
    blur_sigma_px: float = BLUR_SIGMA_PX,
    size_px: tuple[int, int] | None = None,
) -> Recovery:
    """Each distal hole's axis in ``xray`` from one shot by fitting the nail design, or a refusal.

    ``initial`` optionally maps hole names to a starting ``xray_from_hole`` (4, 4) (e.g. the
    previous shot's answer moved by the tracked C-arm); missing holes start from the detectors,
    and a given start is fitted alone (no mirror candidate).  ``size_px`` (width, height) is the
    calibrated detector size for :func:`check_shot` (default: the shot's own).
    """
    K = np.asarray(K, dtype=np.float64)
    if not isinstance(nail, NailDesign):
        raise TypeError(f"nail: expected a NailDesign, got {type(nail).__name__}")
    initial = dict(initial or {})
    try:
        shape = getattr(image, "shape", (0, 0))
        check_shot(image, size_px or ((shape[-1], shape[0]) if len(shape) == 2 else (0, 0)))
        band, ellipses = detect_holes(image, K, distortion, nail)
        values = _undistort(image, K, distortion)
        holes = _fit_all(values, K, nail, band, ellipses, initial, blur_sigma_px)
    except RecoveryRefused as refusal:
        return Recovery.refused(METHOD, str(refusal))
    estimates, worst, fits, _ = holes
    xs = [f.xray_from_hole[:3, 0] for f in fits]
    spread = max(_angle_deg(a, b) for a in xs for b in xs)
    zs = [e.axis_xray.direction for e in estimates]
    hole_spread = max(_angle_deg(a, b) for a in zs for b in zs)
    quality = {"max_chi": worst, "nail_axis_spread_deg": spread, "band_width_px": band.width_px}
    spacing = _spacing_error_mm(nail, estimates)
    quality["hole_spacing_error_mm"] = spacing
    quality["hole_axis_spread_deg"] = hole_spread
    if hole_spread > MAX_HOLE_AXIS_SPREAD_DEG:
        return Recovery.refused(
            METHOD,
            f"the holes' axes disagree by {hole_spread:.1f} deg > {MAX_HOLE_AXIS_SPREAD_DEG} "
            "(more than the nail can bend between them)",
            **quality,
        )
    if spacing > MAX_SPACING_ERROR_MM:
        return Recovery.refused(
            METHOD,
            f"the fitted holes are {spacing:.1f} mm off the design's spacing: not this nail "
            "(a nail of other size looks like this one at another depth)",
            **quality,
        )
    if worst > MAX_CHI:
        return Recovery.refused(
            METHOD, f"the nail model does not fit: chi {worst:.2f} > {MAX_CHI}", **quality
        )
    if spread > MAX_NAIL_AXIS_SPREAD_DEG:
        return Recovery.refused(
            METHOD,
            f"the holes' nail axes disagree by {spread:.1f} deg > {MAX_NAIL_AXIS_SPREAD_DEG}",
            **quality,
        )
    for est in estimates:
        if est.quality["sign_margin"] < MIN_SIGN_MARGIN:
            return Recovery.refused(
                METHOD,
                f"hole {est.name}: tilt sign unresolved (mirror cost margin "
                f"{est.quality['sign_margin']:.1f} < {MIN_SIGN_MARGIN})",
                **quality,
            )
        if est.quality["moved_mm"] > MAX_MOVE_MM:
            return Recovery.refused(
                METHOD,
                f"hole {est.name}: the fit moved {est.quality['moved_mm']:.1f} mm from the "
                "detected hole",
                **quality,
            )
    return Recovery(METHOD, "ok", tuple(estimates), quality=quality)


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


def _choose_jointly(candidates: list[list[PieceFit]]) -> tuple[list[PieceFit], list[float]]:
    """One candidate per hole: the lowest total cost among the combinations whose hole axes agree
    within ``MAX_HOLE_AXIS_SPREAD_DEG`` (one nail: a tilt and its mirror are decided for all its
    holes together), with each hole's margin: the least extra cost of a consistent combination
    that turns that hole's axis by ``SAME_AXIS_DEG`` or more.  Without a consistent combination,
    each hole's own best (the spread check then refuses)."""
    import itertools

    def axis(fit: PieceFit) -> np.ndarray:
        return fit.xray_from_hole[:3, 2]

    combos = []
    for combo in itertools.product(*candidates):
        spread = max(_angle_deg(axis(a), axis(b)) for a in combo for b in combo)
        if spread <= MAX_HOLE_AXIS_SPREAD_DEG:
            combos.append((sum(f.cost for f in combo), combo))
    if not combos:
        chosen = [min(c, key=lambda fit: fit.cost) for c in candidates]
        margins = []
        for best, own in zip(chosen, candidates, strict=True):
            rivals = [
                f.cost - best.cost for f in own if _angle_deg(axis(f), axis(best)) >= SAME_AXIS_DEG
            ]
            margins.append(min(rivals, default=np.inf))
        return chosen, margins
    combos.sort(key=lambda item: item[0])
    total, chosen = combos[0]
    margins = [np.inf] * len(chosen)
    for other_total, combo in combos[1:]:
        for i, (a, b) in enumerate(zip(chosen, combo, strict=True)):
            if _angle_deg(axis(a), axis(b)) >= SAME_AXIS_DEG:
                margins[i] = min(margins[i], other_total - total)
    return list(chosen), margins


def _fit_all(values, K, nail, band, ellipses, initial, sigma):
    f = float(K[0, 0] + K[1, 1]) / 2
    K_inv = np.linalg.inv(K)
    mu = _mu_effective(nail)
    centres = [np.array(e.centre_px, dtype=np.float64) for e in ellipses]
    along = band.direction.copy()
    if len(centres) >= 2:
        along = centres[-1] - centres[0]  # toward proximal
    elif np.dot(along, centres[0] - np.mean(band.extent_px) * band.direction) < 0:
        along = -along
    along /= np.linalg.norm(along)
    estimates, fits, worst, rois = [], [], 0.0, []
    for hole, ellipse, c_px in zip(nail.holes, ellipses, centres, strict=True):
        t = float(c_px @ band.direction)
        width = float(band.width_at(np.array([t]))[0])
        depth = f * nail.diameter_mm / max(width, 1.0)
        ray = K_inv @ np.r_[c_px, 1.0]
        centre = ray / ray[2] * depth
        ray = ray / np.linalg.norm(ray)
        x_hint = _back_project_direction(K_inv, c_px, along, depth)
        scale = f / depth  # px per mm at the nail
        roi = Roi(
            values,
            K,
            c_px,
            along,
            ROI_ALONG_MM * scale,
            (nail.diameter_mm / 2 + ROI_MARGIN_MM) * scale,
        )
        if hole.name in initial:
            starts = [np.asarray(initial[hole.name], dtype=np.float64)]
        else:
            tilt = np.radians(hole_tilt_deg(ellipse.axis_ratio, nail, hole.diameter_mm))
            lean = _back_project_direction(K_inv, c_px, ellipse.minor_direction, depth)
            lean -= ray * (lean @ ray)
            lean /= np.linalg.norm(lean)
            starts = [
                _frame(ray + s * np.tan(max(tilt, np.radians(1.0))) * lean, x_hint, centre)
                for s in (1.0, -1.0)
            ]
        fits_here = [fit_hole(roi, s, nail, hole.diameter_mm / 2, mu, sigma) for s in starts]
        rois.append((roi, fits_here, centre, ray))
    # a second pass: each hole also starts from the other holes' best orientation (the holes of
    # one nail are parallel to within the bend and torsion, well under a degree)
    if len(rois) > 1 and not initial:
        bests = [min(fits_here, key=lambda fit: fit.cost) for _, fits_here, _, _ in rois]
        for i, (roi, fits_here, centre, _) in enumerate(rois):
            for j, other in enumerate(bests):
                if j == i:
                    continue
                start = other.xray_from_hole.copy()
                start[:3, 3] = centre
                fits_here.append(
                    fit_hole(roi, start, nail, nail.holes[i].diameter_mm / 2, mu, sigma)
                )
    chosen, margins = _choose_jointly([fits_here for _, fits_here, _, _ in rois])
    for hole, (roi, _, centre, ray), best, margin in zip(
        nail.holes, rois, chosen, margins, strict=True
    ):
        frame = best.xray_from_hole
        point, direction = frame[:3, 3], frame[:3, 2]
        if direction[2] < 0:
            direction = -direction
        offset = point - centre
        moved = float(np.linalg.norm(offset - ray * (offset @ ray)))
        worst = max(worst, best.chi)
        fits.append(best)
        estimates.append(
            HoleEstimate(
                hole.name,
                Axis(point, direction),
                {
                    "chi": best.chi,
                    "sign_margin": float(margin),
                    "tilt_deg": _angle_deg(direction, point),
                    "depth_mm": float(point[2]),
                    "moved_mm": moved,
                    "n_px": float(best.n_px),
                    "noise_sqrt_counts": roi.noise,
                },
            )
        )
    return estimates, worst, fits, [roi for roi, _, _, _ in rois]
