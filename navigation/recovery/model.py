"""Model-based hole-axis recovery ("ours", issue 5): 2D/3D intensity registration of the nail.

One shot, no fronto-parallel view needed.  Per distal hole, a short straight piece of the nail
design (a cylinder of the nail's diameter, ``SEGMENT_HALF_MM`` either side of the hole, minus the
hole's cylinder) is posed in 6-DOF in the ``xray`` frame; each hole gets its own piece, so the
nail's bend (an arc of a few mm over 200 mm) does not misfit.  In a region of interest around the
hole (``ROI_ALONG_MM`` along the nail, the nail's width plus ``ROI_MARGIN_MM`` across) the expected
grey levels are

    m(u, v) = exp(P(u, v)) * G_sigma * exp(-mu L_material - k_c L_canal)

with the exact ray lengths of :mod:`navigation.recovery.projection` (which agrees with the
renderer's ``models.raycast``), ``mu`` the nail material's attenuation less that of the marrow it
displaces, ``P`` a smooth background (log grey levels: cubic B-splines along the nail times a
quadratic across, :data:`navigation.recovery.piecefit.BACKGROUND`) fitted jointly, ``G_sigma`` the
detector's Gaussian blur (``blur_sigma_px``) and a *canal* term: the reamed medullary canal
around the nail (radius ``r_c``, a prior of 0.5 +- 0.5 mm beyond the nail's) whose filling may
differ from the bone beyond it by ``k_c`` (both fitted): its edge, half a millimetre outside the
nail's, would otherwise bias the nail's apparent width and with it the depth.  The fit
maximises the Poisson likelihood of the grey levels (the gain from the shot's own noise), by
Levenberg-Marquardt / Fisher scoring with the exact Jacobian
(:mod:`navigation.recovery.piecefit`); least squares on square-root counts, the first version's
choice, is biased in the nearly black nail (a fraction of a quantum per pixel).

Initialisation: the fronto-parallel detectors (:func:`navigation.recovery.frontoparallel.
detect_holes`): the band's width gives the depth, the two hole centres the nail's direction, each
ellipse's ratio the tilt of the hole from its ray; the depth is then taken from a short scan
along the ray (the apparent width puts it a few per cent deep).  A tilt and its mirror (about the
hole centre) give the same picture up to perspective (the near rim is magnified about 2 % more
than the far one), so both are fitted and the one with the lower cost is kept; ``sign_margin`` is
their cost difference in deviance units (noise variances).  Coarse to fine: every start is first
fitted on the shot binned 2 x 2 (and a hole with no answer near another's best also from that
orientation); the distinct answers are refined on the shot itself, where the costs, margins and
checks are taken.  The fits of a pass run on ``FIT_THREADS`` threads.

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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from models.materials import load_attenuation_table
from models.nail import NailDesign
from navigation.calibration.distortion import Distortion
from navigation.geometry import Axis
from navigation.recovery import poisson, projection
from navigation.recovery.frontoparallel import _undistort, detect_holes, hole_tilt_deg
from navigation.recovery.piecefit import (
    STOP_DECREASE_NOISE_VAR,
    PieceFit,
    PieceModel,
    Roi,
    fit_piece,
    start_cost,
)
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot

__all__ = ["METHOD", "fit_hole", "nail_consistency", "recover_model", "warm_up"]

METHOD = "model"
ROI_ALONG_MM = 9.0  # ROI half-length along the nail (the tip is 15 mm from the first hole)
ROI_MARGIN_MM = 2.0  # ROI beyond the nail's contour, each side
SEGMENT_HALF_MM = 20.0  # the straight nail piece modelled around each hole
BLUR_SIGMA_PX = 1.0  # focal spot and detector blur of the calibrated C-arm (about 0.99 px)
BACKGROUND_DEGREE = 2
MAX_CHI = 1.6  # Pearson residual RMS
# every start is first fitted on 2 x 2 binned pixels (a quarter of the work); the distinct
# answers are then refined on the shot itself, where costs, margins and checks are taken
COARSE_BIN = 2
FIT_THREADS = 2  # the fits of a pass run on this many threads
COARSE_STOP_DECREASE = 1.0  # noise variances: the coarse fits need only reach the basin
# the nail's apparent width puts a start a few per cent too deep (its edges' gradient peaks lie
# inside the silhouette); the depths tried along the hole's ray before fitting, as fractions
DEPTH_SCAN = tuple(np.linspace(0.95, 1.01, 7))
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


def warm_up() -> None:
    """Load the method's compiled kernels (the ray lengths, the Poisson terms) now: a first call
    holds Python's lock while it loads, e.g. while a robot's heartbeat thread must run."""
    projection.warm_up()
    poisson.warm_up()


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
    extras: np.ndarray | None = None,
    background: np.ndarray | None = None,
    stop_decrease: float = STOP_DECREASE_NOISE_VAR,
) -> PieceFit:
    """The fitted pose (and background) of one hole's nail piece from ``start`` (4, 4);
    ``extras`` and ``background`` optionally start those (e.g. from a coarse fit); the fit
    stops when a step gains less than ``stop_decrease`` noise variances."""
    piece = PieceModel(nail.diameter_mm / 2, SEGMENT_HALF_MM, hole_r, mu, sigma)
    return fit_piece(roi, start, piece, background, extras=extras, stop_decrease=stop_decrease)


def _refined(view: _HoleView, coarse: PieceFit, nail, hole_r, mu, sigma) -> PieceFit:
    """``coarse`` (a fit on the binned shot) refined on the shot, from its pose, extras and
    background (a binned pixel holds ``COARSE_BIN**2`` pixels' counts)."""
    background = None
    if coarse.background.shape == view.roi.unit.shape:
        background = coarse.background - np.log(COARSE_BIN**2) * view.roi.unit
    return fit_hole(
        view.roi, coarse.xray_from_hole, nail, hole_r, mu, sigma, coarse.extras, background
    )


def binned(values: np.ndarray, K: np.ndarray, sigma: float, b: int = COARSE_BIN):
    """The shot summed over ``b`` x ``b`` pixels (still Poisson quanta times the gain), its
    intrinsics (px of the binned grid) and the blur there: the detector's ``sigma`` (px) and the
    binning's own spread ((b^2 - 1) / 12 px^2), in binned px."""
    h, w = values.shape[0] // b * b, values.shape[1] // b * b
    # OpenCV's area resampling is the block mean (exact for an integer factor), times b^2
    block_mean = cv2.resize(
        values[:h, :w].astype(np.float32), (w // b, h // b), interpolation=cv2.INTER_AREA
    )
    coarse = block_mean.astype(np.float64) * (b * b)
    K_coarse = K.copy()
    K_coarse[:2] /= b
    K_coarse[:2, 2] = (K[:2, 2] - (b - 1) / 2) / b
    return coarse, K_coarse, float(np.sqrt(sigma**2 + (b * b - 1) / 12) / b)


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
    nail_axes = [f.xray_from_hole[:3, 0] for f in fits]
    quality, reason = nail_consistency(nail, estimates, nail_axes, worst)
    quality["band_width_px"] = band.width_px
    if reason is not None:
        return Recovery.refused(METHOD, reason, **quality)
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


def nail_consistency(
    nail: NailDesign, estimates: list[HoleEstimate], nail_axes: list[np.ndarray], worst_chi: float
) -> tuple[dict[str, float], str | None]:
    """The checks that the fitted holes are one nail of this design: their quality figures and
    the first failed check's reason (None: all pass).

    ``nail_axes`` are the fits' nail directions (unit, ``xray``), ``worst_chi`` the largest
    Pearson residual RMS.  In order: the holes' axes within ``MAX_HOLE_AXIS_SPREAD_DEG``, their
    spacing within ``MAX_SPACING_ERROR_MM`` of the design's, chi within ``MAX_CHI``, the nail
    axes within ``MAX_NAIL_AXIS_SPREAD_DEG``.
    """
    zs = [e.axis_xray.direction for e in estimates]
    hole_spread = max(_angle_deg(a, b) for a in zs for b in zs)
    spread = max(_angle_deg(a, b) for a in nail_axes for b in nail_axes)
    spacing = _spacing_error_mm(nail, estimates)
    quality = {
        "max_chi": worst_chi,
        "nail_axis_spread_deg": spread,
        "hole_spacing_error_mm": spacing,
        "hole_axis_spread_deg": hole_spread,
    }
    if hole_spread > MAX_HOLE_AXIS_SPREAD_DEG:
        reason = (
            f"the holes' axes disagree by {hole_spread:.1f} deg > {MAX_HOLE_AXIS_SPREAD_DEG} "
            "(more than the nail can bend between them)"
        )
    elif spacing > MAX_SPACING_ERROR_MM:
        reason = (
            f"the fitted holes are {spacing:.1f} mm off the design's spacing: not this nail "
            "(a nail of other size looks like this one at another depth)"
        )
    elif worst_chi > MAX_CHI:
        reason = f"the nail model does not fit: chi {worst_chi:.2f} > {MAX_CHI}"
    elif spread > MAX_NAIL_AXIS_SPREAD_DEG:
        reason = f"the holes' nail axes disagree by {spread:.1f} deg > {MAX_NAIL_AXIS_SPREAD_DEG}"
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


@dataclass(frozen=True)
class _HoleView:
    """One hole's regions of interest (full and binned), detected centre (mm) and unit ray."""

    roi: Roi
    coarse: Roi
    centre: np.ndarray
    ray: np.ndarray
    starts: list[np.ndarray]


def _along_direction(band, centres):
    along = band.direction.copy()
    if len(centres) >= 2:
        along = centres[-1] - centres[0]  # toward proximal
    elif np.dot(along, centres[0] - np.mean(band.extent_px) * band.direction) < 0:
        along = -along
    return along / np.linalg.norm(along)


def _hole_view(values, coarse, K, K_coarse, nail, band, hole, ellipse, c_px, along, initial):
    f = float(K[0, 0] + K[1, 1]) / 2
    K_inv = np.linalg.inv(K)
    width = float(band.width_at(np.array([float(c_px @ band.direction)]))[0])
    depth = f * nail.diameter_mm / max(width, 1.0)
    ray = K_inv @ np.r_[c_px, 1.0]
    centre = ray / ray[2] * depth
    ray = ray / np.linalg.norm(ray)
    x_hint = _back_project_direction(K_inv, c_px, along, depth)
    scale = f / depth  # px per mm at the nail
    half_along = ROI_ALONG_MM * scale
    half_across = (nail.diameter_mm / 2 + ROI_MARGIN_MM) * scale
    roi = Roi(values, K, c_px, along, half_along, half_across)
    b = COARSE_BIN
    roi_coarse = Roi(
        coarse, K_coarse, (c_px - (b - 1) / 2) / b, along, half_along / b, half_across / b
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
    return _HoleView(roi, roi_coarse, centre, ray, starts)


def _distinct(fits: list[PieceFit]) -> list[PieceFit]:
    """The lowest-cost fit of each group whose hole axes agree within ``SAME_AXIS_DEG``."""
    kept: list[PieceFit] = []
    for fit in sorted(fits, key=lambda f: f.cost):
        z = fit.xray_from_hole[:3, 2]
        if all(_angle_deg(z, k.xray_from_hole[:3, 2]) >= SAME_AXIS_DEG for k in kept):
            kept.append(fit)
    return kept


def _at_depth(pose: np.ndarray, factor: float) -> np.ndarray:
    """``pose`` moved along its centre's ray from the source (the ``xray`` origin) by
    ``factor``."""
    out = pose.copy()
    out[:3, 3] *= factor
    return out


def _best_depth(view: _HoleView, start, nail, hole_r, mu, sigma) -> float:
    """The ``DEPTH_SCAN`` fraction whose start scores best on the binned shot."""
    piece = PieceModel(nail.diameter_mm / 2, SEGMENT_HALF_MM, hole_r, mu, sigma)
    costs = [start_cost(view.coarse, _at_depth(start, f), piece) for f in DEPTH_SCAN]
    return float(DEPTH_SCAN[int(np.argmin(costs))])


def _in_parallel(jobs: list) -> list:
    """Run the fits ``jobs`` (callables) on up to ``FIT_THREADS`` threads, results in order: the
    ray kernel, the blur and numpy's array work release Python's lock, so the holes' fits share
    the cores."""
    if len(jobs) <= 1 or FIT_THREADS <= 1:
        return [job() for job in jobs]
    # BLAS's own threads on the small normal equations would only contend with ours
    with threadpool_limits(1, user_api="blas"), ThreadPoolExecutor(FIT_THREADS) as pool:
        return list(pool.map(lambda job: job(), jobs))


def _grouped(flat: list, keys: list[int], n: int) -> list[list]:
    groups: list[list] = [[] for _ in range(n)]
    for key, item in zip(keys, flat, strict=True):
        groups[key].append(item)
    return groups


@dataclass(frozen=True)
class _Fitter:
    """The holes' fits of one shot: on the shot itself or on its binned copy."""

    views: list[_HoleView]
    nail: NailDesign
    mu: float
    sigma: float
    sigma_coarse: float

    def radius(self, i: int) -> float:
        return self.nail.holes[i].diameter_mm / 2

    def full(self, i: int, start: np.ndarray):
        return lambda: fit_hole(
            self.views[i].roi, start, self.nail, self.radius(i), self.mu, self.sigma
        )

    def coarse(self, i: int, start: np.ndarray):
        return lambda: fit_hole(
            self.views[i].coarse,
            start,
            self.nail,
            self.radius(i),
            self.mu,
            self.sigma_coarse,
            stop_decrease=COARSE_STOP_DECREASE,
        )

    def refine(self, i: int, coarse: PieceFit):
        return lambda: _refined(
            self.views[i], coarse, self.nail, self.radius(i), self.mu, self.sigma
        )

    def depth(self, i: int) -> float:
        view = self.views[i]
        return _best_depth(
            view, view.starts[0], self.nail, self.radius(i), self.mu, self.sigma_coarse
        )


def _cross_starts(first: list[list[PieceFit]]) -> list[tuple[int, np.ndarray]]:
    """(hole, start) for each hole with no answer within ``MAX_HOLE_AXIS_SPREAD_DEG`` of another
    hole's best: that best's orientation at the hole's own best centre (the holes of one nail
    are parallel to within the bend and torsion, well under a degree)."""
    bests = [min(fits, key=lambda f: f.cost) for fits in first]
    starts = []
    for i, own in enumerate(first):
        for j, other in enumerate(bests):
            z = other.xray_from_hole[:3, 2]
            if j == i or any(
                _angle_deg(z, f.xray_from_hole[:3, 2]) <= MAX_HOLE_AXIS_SPREAD_DEG for f in own
            ):
                continue
            start = other.xray_from_hole.copy()
            start[:3, 3] = bests[i].xray_from_hole[:3, 3]
            starts.append((i, start))
    return starts


def _run(jobs: list[tuple[int, object]], n: int) -> list[list]:
    """The (hole, fit job) pairs run (:func:`_in_parallel`), their results grouped per hole."""
    results = _in_parallel([job for _, job in jobs])
    return _grouped(results, [i for i, _ in jobs], n)


def _candidates(views, nail, mu, sigma, sigma_coarse, initial):
    """Per hole, the fits on the shot: a given start fitted there alone; otherwise both mirror
    starts (at the scanned depth) and the cross starts on the binned shot, whose distinct
    answers are refined on the shot."""
    fitter = _Fitter(views, nail, mu, sigma, sigma_coarse)
    n = len(views)
    if initial:
        return _run([(i, fitter.full(i, s)) for i, v in enumerate(views) for s in v.starts], n)
    # one depth per hole: its mirror starts share it
    depths = _in_parallel([lambda i=i: fitter.depth(i) for i in range(n)])
    first = _run(
        [
            (i, fitter.coarse(i, _at_depth(s, depths[i])))
            for i, v in enumerate(views)
            for s in v.starts
        ],
        n,
    )
    second = _run([(i, fitter.coarse(i, s)) for i, s in _cross_starts(first)], n)
    coarse = [a + b for a, b in zip(first, second, strict=True)]
    return _run([(i, fitter.refine(i, c)) for i in range(n) for c in _distinct(coarse[i])], n)


def _fit_all(values, K, nail, band, ellipses, initial, sigma):
    mu = _mu_effective(nail)
    centres = [np.array(e.centre_px, dtype=np.float64) for e in ellipses]
    along = _along_direction(band, centres)
    coarse, K_coarse, sigma_coarse = binned(values, K, sigma)
    views = _in_parallel(
        [
            lambda h=hole, e=ellipse, c=c_px: _hole_view(
                values, coarse, K, K_coarse, nail, band, h, e, c, along, initial
            )
            for hole, ellipse, c_px in zip(nail.holes, ellipses, centres, strict=True)
        ]
    )
    candidates = _candidates(views, nail, mu, sigma, sigma_coarse, initial)
    chosen, margins = _choose_jointly(candidates)
    estimates, fits, worst = [], [], 0.0
    for hole, view, best, margin in zip(nail.holes, views, chosen, margins, strict=True):
        frame = best.xray_from_hole
        point, direction = frame[:3, 3], frame[:3, 2]
        if direction[2] < 0:
            direction = -direction
        offset = point - view.centre
        moved = float(np.linalg.norm(offset - view.ray * (offset @ view.ray)))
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
                    "noise_sqrt_counts": view.roi.noise,
                },
            )
        )
    return estimates, worst, fits, [view.roi for view in views]
