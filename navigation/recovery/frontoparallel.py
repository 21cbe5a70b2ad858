"""Fronto-parallel hole-axis recovery and the C-arm positioning aid (Yaniv & Joskowicz, seed 001).

Pipeline (seed 001 §3.2-3.3), on the undistorted shot:

1. Edges: Canny on the square root of the counts (Poisson variance stabilised), sigma 1.5 px.
2. Nail band: a band Hough transform over (theta, rho, width): an edge pixel votes for the
   band's near line only if its gradient points out of the band (brighter outside, the seed's
   "darker between the lines" constraint, by gradient polarity), for widths the nail's 11 mm can
   have between 0.3 and 0.95 SID; the best band whose inside is darker than its outside wins.
3. Holes: a nail-width window swept along the medial axis; the ``len(nail.holes)`` windows with
   the most interior edge pixels (non-overlapping) hold the holes.
4. Each hole's edges are reduced to those on their convex hull (outliers can only lie inside a
   hole: nothing is seen through the nail) and fitted with an ellipse, algebraic then geometric.
5. Pose (fronto-parallel: the projection of the holes is a similarity): ``z = f d / d_im`` with
   ``d`` the hole diameter and ``d_im`` the mean ellipse diameter.  The visible outline of a
   through-hole is its far (detector-side) rim, which is magnified least, so ``f d / d_im`` is the
   depth of that rim; the centre lies the nail's half-thickness at the rim nearer the source
   (``HoleEstimate.quality["rim_depth_mm"]`` says by how much).  Each centre is back-projected
   at its own z and its axis is the ray through it (the hole axis is assumed parallel to the
   ray), directed from the source toward the detector (+z, lateral at true lateral).

Refusals: :func:`check_shot` failures, no nail band, fewer holes than the design, a poor ellipse
fit (RMS residual over ``MAX_RESIDUAL_PX``), and holes too elliptic for the fronto-parallel
assumption (axis ratio under ``MIN_AXIS_RATIO``): then :func:`positioning_aid` says how to turn the
C-arm instead.

Positioning aid: a through-hole of length ``L`` (the nail's thickness) and diameter ``d`` whose
axis is tilted by ``a`` from the ray shows an outline narrowed across the tilt to
``d cos a - L sin a``: minor/major = ``cos a - (L/d) sin a``; measured on rendered shots the
effective L is half the nail's diameter (``OUTLINE_TILT_FACTOR``), about 2 % per degree, far
more than a thin disc's ``cos a`` (``acos(minor/major)`` would read a 0.9 ratio as 26 deg where
it is about 5 deg; :func:`thin_disc_tilt_deg` gives it for comparison).  The tilt is a rotation
about the ellipse's major axis; its components about image x and image y are the C-arm's
``angular`` and ``orbital`` rotations
(at true lateral image x is -world x, the femur axis, and image y is -world z, the vertical).
One ellipse cannot tell the tilt's sign: :func:`positioning_aid` reports one of the two
corrections (``+-``), and :func:`resolve_sign` picks the right one from a second shot taken after a
trial move (the aid's loop: move by the aid, shoot, and if the holes got rounder keep going,
otherwise the other sign).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from models.nail import NailDesign
from navigation.calibration.distortion import Distortion, undistortion_maps
from navigation.geometry import Axis
from navigation.recovery.ellipse import Ellipse, fit_ellipse
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot

__all__ = [
    "METHOD",
    "NailBand",
    "PositioningAid",
    "detect_holes",
    "find_nail_band",
    "hole_tilt_deg",
    "positioning_aid",
    "recover_frontoparallel",
    "resolve_sign",
]

METHOD = "frontoparallel"
EDGE_SIGMA_PX = 1.5
CANNY_LOW, CANNY_HIGH = 3.0, 8.0  # Sobel of sqrt(counts) after the blur
THETA_STEP_DEG = 1.0
GRADIENT_TOLERANCE_DEG = 6.0
DEPTH_RANGE_MM = (300.0, 1000.0)  # source to nail, mm: the band widths searched
MIN_BAND_VOTES = 60
DARKNESS_RATIO = 0.5  # inside median / outside median of a nail band
MIN_HOLE_EDGES = 20
HULL_TOLERANCE_PX = 1.5
MAX_RESIDUAL_PX = 1.0
MIN_AXIS_RATIO = 0.9
DIAMETER_TOLERANCE = 0.35  # fitted diameter vs expected at the band's depth

# The measured outline narrows as if the hole were about half the nail's diameter long (the
# edge sits at half contrast, where one wall of the cannulated nail still lets some through):
# on rendered shots minor/major = cos a - k sin a with k = 0.7-1.4, mean 1.05, for this nail's
# 11/5.2 = 2.1, so k = 0.5 * L / d.
OUTLINE_TILT_FACTOR = 0.5

# Which C-arm joint turns the image about which image axis, and with which sign.  Verified on
# rendered shots (tests/navigation/recovery/test_frontoparallel.py): a positive rotation about
# image x is ``ANGULAR_SIGN * angular``, about image y ``ORBITAL_SIGN * orbital``.
ANGULAR_SIGN = 1.0
ORBITAL_SIGN = 1.0


@dataclass(frozen=True)
class NailBand:
    """The nail's two contour lines in the (undistorted) image: medial axis and width, px."""

    point_px: np.ndarray  # origin of the (along, across) coordinates
    direction: np.ndarray  # unit, along the nail
    normal: np.ndarray  # unit, across
    width_px: float
    extent_px: tuple[float, float]  # along-axis coordinates of the band's contour edges
    votes: int
    near_coef: np.ndarray  # contour offsets (along normal) as quadratics in the along coordinate
    far_coef: np.ndarray

    def medial_offset(self, t: np.ndarray) -> np.ndarray:
        """Offset along ``normal`` of the medial axis at along-coordinates ``t``."""
        return (np.polyval(self.near_coef, t) + np.polyval(self.far_coef, t)) / 2

    def width_at(self, t: np.ndarray) -> np.ndarray:
        return np.polyval(self.far_coef, t) - np.polyval(self.near_coef, t)


def _as_design(nail: NailDesign) -> NailDesign:
    if not isinstance(nail, NailDesign):
        raise TypeError(f"nail: expected a NailDesign, got {type(nail).__name__}")
    return nail


def _undistort(image: np.ndarray, K: np.ndarray, distortion: Distortion | None) -> np.ndarray:
    values = image.astype(np.float32)
    if distortion is None or not np.any(distortion.as_array()):
        return values
    h, w = image.shape
    map_x, map_y = undistortion_maps(K, distortion, (w, h))
    return cv2.remap(values, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _edges(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(edge points (N, 2) x/y, gradient (N, 2), smoothed sqrt image)."""
    root = cv2.sqrt(cv2.max(np.asarray(values, dtype=np.float32), 0.0))
    smooth = cv2.GaussianBlur(root, (0, 0), EDGE_SIGMA_PX)
    scale = 16.0  # Canny takes int16 gradients
    gx = cv2.Sobel(smooth, cv2.CV_16S, 1, 0, ksize=3, scale=scale)
    gy = cv2.Sobel(smooth, cv2.CV_16S, 0, 1, ksize=3, scale=scale)
    edges = cv2.Canny(gx, gy, CANNY_LOW * scale, CANNY_HIGH * scale, L2gradient=True)
    found = cv2.findNonZero(edges)
    if found is None:
        return np.zeros((0, 2)), np.zeros((0, 2)), smooth
    points = found.reshape(-1, 2).astype(np.float64)  # x, y in row-major order
    return points, _sobel_at(smooth, found.reshape(-1, 2)), smooth


def _sobel_at(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The 3x3 Sobel gradient (x, y) of ``image`` at integer (N, 2) x/y points, as float64 (the
    full-image ``cv2.Sobel`` there, reflect-101 border)."""
    h, w = image.shape
    x, y = points[:, 0], points[:, 1]

    def reflect(i: np.ndarray, n: int) -> np.ndarray:
        return np.abs(np.where(i >= n, 2 * (n - 1) - i, i))

    xm, xp = reflect(x - 1, w), reflect(x + 1, w)
    ym, yp = reflect(y - 1, h), reflect(y + 1, h)

    def at(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return image[rows, cols].astype(np.float64)

    gx = (at(ym, xp) + 2 * at(y, xp) + at(yp, xp)) - (at(ym, xm) + 2 * at(y, xm) + at(yp, xm))
    gy = (at(yp, xm) + 2 * at(yp, x) + at(yp, xp)) - (at(ym, xm) + 2 * at(ym, x) + at(ym, xp))
    return np.column_stack([gx, gy])


def _band_darkness(smooth: np.ndarray, band: NailBand) -> tuple[float, float]:
    """Median of the smoothed image inside the band and just outside it, over its extent."""
    lo, hi = band.extent_px
    t = np.linspace(lo, hi, max(int(hi - lo) // 4, 8))
    h, w = smooth.shape

    def sample(offsets: np.ndarray) -> np.ndarray:
        across = band.medial_offset(t)[:, None] + offsets[None, :]
        pts = (
            t[:, None, None] * band.direction[None, None, :]
            + across[:, :, None] * band.normal[None, None, :]
        ).reshape(-1, 2)
        keep = (pts[:, 0] >= 0) & (pts[:, 0] < w - 1) & (pts[:, 1] >= 0) & (pts[:, 1] < h - 1)
        pts = np.round(pts[keep]).astype(int)
        return smooth[pts[:, 1], pts[:, 0]]

    half = band.width_px / 2
    inside = sample(np.linspace(-0.3 * half, 0.3 * half, 3))
    outside = sample(np.array([-half - 6.0, half + 6.0]))
    if inside.size == 0 or outside.size == 0:
        return np.inf, 0.0
    return float(np.median(inside)), float(np.median(outside))


def find_nail_band(
    points: np.ndarray, gradient: np.ndarray, smooth: np.ndarray, width_range_px: tuple
) -> NailBand:
    """The nail band by a (theta, rho, width) Hough transform with gradient polarity."""
    magnitude = np.hypot(gradient[:, 0], gradient[:, 1])
    keep = magnitude > 0
    points, gradient, magnitude = points[keep], gradient[keep], magnitude[keep]
    if len(points) < 2 * MIN_BAND_VOTES:
        raise RecoveryRefused("no nail band found: too few edges in the shot")
    unit = gradient / magnitude[:, None]
    w_lo, w_hi = int(np.floor(width_range_px[0])), int(np.ceil(width_range_px[1]))
    widths = np.arange(w_lo, w_hi + 1)
    rho_max = int(np.ceil(np.hypot(*smooth.shape))) + 2
    n_bins = 2 * rho_max + w_hi + 2
    cos_tol = np.cos(np.radians(GRADIENT_TOLERANCE_DEG))
    thetas = np.radians(np.arange(0.0, 180.0, THETA_STEP_DEG))
    near, far = _polar_votes(points, unit, thetas, n_bins, rho_max, cos_tol)
    near, far = _smooth3(near), _smooth3(far)  # darker / brighter at larger rho
    n = n_bins - w_hi - 1
    candidates = []
    # score[w, r] = min(near[r], far[r + w]): both contour lines must be there, so only the
    # rho bins whose near line alone has the votes can score
    for i, theta in enumerate(thetas):
        rows = np.flatnonzero(near[i, :n] >= MIN_BAND_VOTES)
        if rows.size == 0:
            continue
        score = np.minimum(near[i, rows][None, :], far[i, rows[None, :] + widths[:, None]])
        best = np.argsort(score, axis=None, kind="stable")[-3:]
        for wi, k in zip(*np.unravel_index(best, score.shape), strict=True):
            if score[wi, k] >= MIN_BAND_VOTES:
                votes = int(score[wi, k])
                candidates.append((votes, theta, int(rows[k]) - rho_max, int(widths[wi])))
    candidates.sort(key=lambda c: -c[0])
    for votes, theta, rho_near, width in candidates[:40]:
        band = _refine_band(points, unit, theta, rho_near, width, votes)
        if band is None:
            continue
        inside, outside = _band_darkness(smooth, band)
        if inside < DARKNESS_RATIO * outside:
            return band
    raise RecoveryRefused("no nail band found: no pair of parallel contours darker inside")


def _polar_votes(
    points: np.ndarray,
    unit: np.ndarray,
    thetas: np.ndarray,
    n_bins: int,
    rho_offset: int,
    cos_tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Line votes with gradient polarity, (n_theta, n_bins) counts each.

    Edge point ``p`` with unit gradient ``g`` votes for the line of normal ``n(theta)`` at
    ``rho = round(p . n) + rho_offset``: into ``near`` when ``g . n < -cos_tol`` (darker toward
    larger rho), into ``far`` when ``g . n > cos_tol``.  Only the few thetas within the
    tolerance of each gradient's direction can vote, so only those are visited.
    """
    step = float(thetas[1] - thetas[0]) if len(thetas) > 1 else np.pi
    n_theta = len(thetas)
    reach = int(np.ceil(np.arccos(np.clip(cos_tol, -1.0, 1.0)) / step)) + 1
    alpha = np.arctan2(unit[:, 1], unit[:, 0])
    index = np.rint(alpha / step).astype(np.int64)[:, None] + np.arange(-reach, reach + 1)
    wrapped = np.mod(index, n_theta)  # theta + pi is the same line with its normal flipped
    cosine = np.cos(alpha[:, None] - thetas[wrapped])  # g . n(theta)
    cos_t, sin_t = np.cos(thetas), np.sin(thetas)
    votes = []
    for side in (cosine < -cos_tol, cosine > cos_tol):
        rows, cols = np.nonzero(side)
        theta = wrapped[rows, cols]
        rho = np.rint(points[rows, 0] * cos_t[theta] + points[rows, 1] * sin_t[theta])
        flat = theta * n_bins + rho.astype(np.int64) + rho_offset
        votes.append(np.bincount(flat, minlength=n_theta * n_bins).reshape(n_theta, n_bins))
    return votes[0], votes[1]


def _smooth3(counts: np.ndarray) -> np.ndarray:
    """Each row's counts summed over three neighbouring bins (``np.convolve`` with ones(3))."""
    out = counts.copy()
    out[:, 1:] += counts[:, :-1]
    out[:, :-1] += counts[:, 1:]
    return out


def _refine_band(points, unit, theta, rho_near, width, votes) -> NailBand | None:
    """Fit both contours as quadratics across the nail's direction (the nail bends), shrinking
    the inlier band from 10 to 2.5 px around them; the extent is that of their inliers."""
    normal = np.array([np.cos(theta), np.sin(theta)])
    direction = np.array([-normal[1], normal[0]])
    t, s = points @ direction, points @ normal
    along = unit @ normal
    cos_tol = np.cos(np.radians(3 * GRADIENT_TOLERANCE_DEG))
    near_coef = np.array([0.0, 0.0, float(rho_near)])
    far_coef = np.array([0.0, 0.0, float(rho_near + width)])
    near = far = None
    for tol in (10.0, 6.0, 4.0, 2.5):
        near = (np.abs(s - np.polyval(near_coef, t)) < tol) & (along < -cos_tol)
        far = (np.abs(s - np.polyval(far_coef, t)) < tol) & (along > cos_tol)
        if near.sum() < 10 or far.sum() < 10:
            return None
        near_coef = np.polyfit(t[near], s[near], 2)
        far_coef = np.polyfit(t[far], s[far], 2)
    t_all = np.concatenate([t[near], t[far]])
    extent = (float(np.percentile(t_all, 0.5)), float(np.percentile(t_all, 99.5)))
    mid = (extent[0] + extent[1]) / 2
    width_px = float(np.polyval(far_coef, mid) - np.polyval(near_coef, mid))
    if width_px <= 0:
        return None
    return NailBand(
        np.zeros(2), direction, normal, width_px, extent, int(votes), near_coef, far_coef
    )


def _hole_windows(
    points: np.ndarray, band: NailBand, count: int, window_px: float
) -> list[np.ndarray]:
    """Edge points of the ``count`` nail-width windows along the medial axis with most edges."""
    t, s = points @ band.direction, points @ band.normal
    margin = 0.3 * band.width_px  # keep clear of the tip's contour across the band
    interior = (
        (np.abs(s - band.medial_offset(t)) < band.width_px / 2 - 3.0)
        & (t > band.extent_px[0] + margin)
        & (t < band.extent_px[1] - margin)
    )
    t_in = t[interior]
    pts_in = points[interior]
    lo = int(np.floor(band.extent_px[0]))
    hist = np.bincount(np.round(t_in - lo).astype(int), minlength=int(band.extent_px[1] - lo) + 2)
    w = max(round(window_px), 3)
    counts = np.convolve(hist, np.ones(w), mode="valid")  # window [i, i + w)
    windows = []
    for _ in range(count):
        i = int(np.argmax(counts))
        if counts[i] < MIN_HOLE_EDGES:
            break
        start = lo + i
        # re-centre the window on the edges it holds, then take them
        sel = (t_in >= start) & (t_in < start + w)
        centre = float(np.median(t_in[sel]))
        sel = np.abs(t_in - centre) < w / 2
        windows.append(pts_in[sel])
        counts[max(i - w, 0) : i + w] = -1
    return windows


def _largest_component(points: np.ndarray) -> np.ndarray:
    """The edge points of the window's largest 8-connected edge chain (a hole's outline is one
    closed chain; a stray contour crossing the window is another)."""
    lo = points.min(0).astype(int) - 1
    size = points.max(0).astype(int) - lo + 2
    mask = np.zeros((size[1], size[0]), np.uint8)
    ij = points.astype(int) - lo
    mask[ij[:, 1], ij[:, 0]] = 1
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    if n <= 2:
        return points
    label = labels[ij[:, 1], ij[:, 0]]
    best = np.argmax(np.bincount(label, minlength=n)[1:]) + 1
    return points[label == best]


def _hull_points(points: np.ndarray) -> np.ndarray:
    """Edge points on (within ``HULL_TOLERANCE_PX`` of) the convex hull of ``points``."""
    hull = cv2.convexHull(points.astype(np.float32))
    distance = np.array([cv2.pointPolygonTest(hull, (float(x), float(y)), True) for x, y in points])
    return points[distance < HULL_TOLERANCE_PX]


def detect_holes(
    image: np.ndarray, K: npt.ArrayLike, distortion: Distortion | None, nail: NailDesign
) -> tuple[NailBand, list[Ellipse]]:
    """The nail band and one ellipse per design hole, most distal first (undistorted px).

    Raises :class:`RecoveryRefused` when the band or a hole is not found.
    """
    K = np.asarray(K, dtype=np.float64)
    nail = _as_design(nail)
    values = _undistort(image, K, distortion)
    points, gradient, smooth = _edges(values)
    f = float(K[0, 0] + K[1, 1]) / 2
    width_range = (
        f * nail.diameter_mm / DEPTH_RANGE_MM[1],
        f * nail.diameter_mm / DEPTH_RANGE_MM[0],
    )
    band = find_nail_band(points, gradient, smooth, width_range)
    windows = _hole_windows(points, band, len(nail.holes), band.width_px)
    if len(windows) < len(nail.holes):
        raise RecoveryRefused(
            f"found {len(windows)} hole(s) along the nail, the design has {len(nail.holes)}"
        )
    scale = band.width_px / nail.diameter_mm  # px per mm at the nail
    ellipses = []
    for pts in windows:
        selected = _hull_points(_largest_component(pts))
        if len(selected) < MIN_HOLE_EDGES:
            raise RecoveryRefused(f"a hole has only {len(selected)} edge pixels on its hull")
        try:
            ellipse = fit_ellipse(selected)
        except ValueError as error:
            raise RecoveryRefused(f"hole ellipse fit failed: {error}") from error
        expected = np.mean([h.diameter_mm for h in nail.holes]) * scale
        if abs(2 * ellipse.major_px - expected) > DIAMETER_TOLERANCE * expected:
            raise RecoveryRefused(
                f"a hole candidate is {2 * ellipse.major_px:.1f} px across where a hole at the "
                f"nail's depth is {expected:.1f} px: not a hole"
            )
        ellipses.append(ellipse)
    # order along the nail: the tip is the band end nearer to the holes
    t = np.array([np.array(e.centre_px) @ band.direction for e in ellipses])
    lo, hi = band.extent_px
    tip_at_low = np.min(t - lo) < np.min(hi - t)
    order = np.argsort(t if tip_at_low else -t)
    return band, [ellipses[i] for i in order]


def _rim_offset_mm(nail: NailDesign, diameter_mm: float) -> float:
    """Depth from the hole centre to its far rim, averaged over the outline (mm)."""
    r_nail, r_hole = nail.diameter_mm / 2, diameter_mm / 2
    along = r_nail  # outline points along the nail: the rim at the full radius
    across = np.sqrt(max(r_nail**2 - r_hole**2, 0.0))  # across: the nail surface curves in
    return float((along + across) / 2)


def recover_frontoparallel(
    image: np.ndarray,
    K: npt.ArrayLike,
    distortion: Distortion | None,
    nail: NailDesign,
    size_px: tuple[int, int] | None = None,
) -> Recovery:
    """Each distal hole's axis from one nearly fronto-parallel lateral shot, or a refusal.

    ``size_px`` is the calibrated detector's (width, height); without it the shot's own size is
    taken (its type, blankness and saturation are still checked).
    """
    K = np.asarray(K, dtype=np.float64)
    try:
        shape = getattr(image, "shape", (0, 0))
        check_shot(image, size_px or (shape[-1], shape[0]) if len(shape) == 2 else (0, 0))
        band, ellipses = detect_holes(image, K, distortion, nail)
    except RecoveryRefused as error:
        return Recovery.refused(METHOD, str(error))
    ratios = [e.axis_ratio for e in ellipses]
    residuals = [e.residual_px for e in ellipses]
    quality = {
        "band_width_px": band.width_px,
        "min_axis_ratio": float(min(ratios)),
        "max_residual_px": float(max(residuals)),
    }
    aid = positioning_aid(ellipses, nail)
    quality |= {"aid_score": aid.score, "aid_angular_deg": aid.angular_deg}
    quality |= {"aid_orbital_deg": aid.orbital_deg}
    if max(residuals) > MAX_RESIDUAL_PX:
        return Recovery.refused(
            METHOD,
            f"hole ellipse fit residual {max(residuals):.2f} px > {MAX_RESIDUAL_PX}",
            **quality,
        )
    if min(ratios) < MIN_AXIS_RATIO:
        return Recovery.refused(
            METHOD,
            f"holes too elliptic for the fronto-parallel assumption (axis ratio "
            f"{min(ratios):.3f} < {MIN_AXIS_RATIO}): turn the C-arm by the positioning aid "
            f"(angular {aid.angular_deg:+.1f} deg, orbital {aid.orbital_deg:+.1f} deg, sign to "
            "be confirmed by a second shot)",
            **quality,
        )
    f = float(K[0, 0] + K[1, 1]) / 2
    K_inv = np.linalg.inv(K)
    holes = []
    for hole, ellipse in zip(nail.holes, ellipses, strict=True):
        rim = f * hole.diameter_mm / ellipse.mean_diameter_px  # z = f d / d_im: the far rim
        offset = _rim_offset_mm(nail, hole.diameter_mm)
        ray = K_inv @ np.array([*ellipse.centre_px, 1.0])
        z = rim - offset
        point = ray / ray[2] * z
        holes.append(
            HoleEstimate(
                hole.name,
                Axis(point, ray / np.linalg.norm(ray)),
                {
                    "axis_ratio": ellipse.axis_ratio,
                    "residual_px": ellipse.residual_px,
                    "centre_u_px": ellipse.centre_px[0],
                    "centre_v_px": ellipse.centre_px[1],
                    "diameter_px": ellipse.mean_diameter_px,
                    "depth_mm": z,
                    "rim_depth_mm": rim,
                    "tilt_deg": hole_tilt_deg(ellipse.axis_ratio, nail, hole.diameter_mm),
                },
            )
        )
    return Recovery(METHOD, "ok", tuple(holes), None, quality)


def hole_tilt_deg(axis_ratio: float, nail: NailDesign, diameter_mm: float) -> float:
    """Tilt (deg) of a through-hole's axis from the ray that narrows it to ``axis_ratio``.

    Solves ``cos a - (L / d) sin a = axis_ratio`` with ``L`` the nail's diameter (the hole's
    length) and ``d`` the hole's.
    """
    ratio = float(np.clip(axis_ratio, 0.0, 1.0))
    k = OUTLINE_TILT_FACTOR * nail.diameter_mm / diameter_mm
    g = lambda a: np.cos(a) - k * np.sin(a) - ratio  # noqa: E731
    if g(0.0) <= 0.0:
        return 0.0
    top = np.arctan2(1.0, k)  # where the outline closes (ratio 0)
    return float(np.degrees(brentq(g, 0.0, top)))


class PositioningAid(NamedTuple):
    """How far from fronto-parallel a shot is and one of the two C-arm corrections.

    ``score`` is 1 - the mean axis ratio (0 when fronto-parallel).  ``(angular_deg,
    orbital_deg)`` is the rotation that makes the holes round, up to a common sign: the other
    correction is its negative (see :func:`resolve_sign`).
    """

    score: float
    angular_deg: float
    orbital_deg: float


def _tilt_vector(ellipses: list[Ellipse], nail: NailDesign) -> tuple[float, np.ndarray]:
    """(tilt deg, unit rotation axis in the image (the mean major axis, sign-free))."""
    tilts, doubled = [], np.zeros(2)
    for ellipse, hole in zip(ellipses, nail.holes, strict=False):
        tilt = hole_tilt_deg(ellipse.axis_ratio, nail, hole.diameter_mm)
        tilts.append(tilt)
        doubled += tilt * np.array([np.cos(2 * ellipse.angle_rad), np.sin(2 * ellipse.angle_rad)])
    angle = 0.5 * np.arctan2(doubled[1], doubled[0])
    axis = np.array([np.cos(angle), np.sin(angle)])
    if axis[0] + axis[1] < 0:  # one of the two signs, the jump placed at diagonal axes
        axis = -axis
    return float(np.mean(tilts)), axis


def positioning_aid(recovery_or_ellipses, nail: NailDesign | None = None) -> PositioningAid:
    """The positioning aid from a :class:`Recovery` (its holes' quality) or from ellipses.

    With ellipses ``nail`` is needed (the hole length and diameter); with a Recovery its
    ``aid_*`` quality figures are returned.
    """
    if isinstance(recovery_or_ellipses, Recovery):
        q = recovery_or_ellipses.quality
        if "aid_score" not in q:
            raise ValueError(f"the recovery has no positioning aid ({recovery_or_ellipses.reason})")
        return PositioningAid(q["aid_score"], q["aid_angular_deg"], q["aid_orbital_deg"])
    ellipses = list(recovery_or_ellipses)
    if not ellipses or nail is None:
        raise ValueError("positioning_aid needs ellipses and the nail design")
    score = 1.0 - float(np.mean([e.axis_ratio for e in ellipses]))
    tilt, axis = _tilt_vector(ellipses, nail)
    # the correction: rotate by -tilt about the major axis; its image-x part is angular, its
    # image-y part orbital (one of the two signs; the other is the negative)
    about_x, about_y = -tilt * axis[0], -tilt * axis[1]
    return PositioningAid(score, ANGULAR_SIGN * about_x, ORBITAL_SIGN * about_y)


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
