"""Seed 001's nail and hole detectors (Yaniv & Joskowicz §3.2), on the undistorted shot.

1. Edges: Canny on the square root of the counts (Poisson variance stabilised).
2. Nail band: a band Hough transform over (theta, rho, width): an edge pixel votes for the
   band's near line only if its gradient points out of the band (brighter outside, the seed's
   "darker between the lines" constraint, by gradient polarity), for the widths the nail's
   diameter has over the depths searched; the best band whose inside is darker than its outside
   wins.
3. Holes: a nail-width window swept along the medial axis; the ``len(nail.holes)`` windows with
   the most interior edge pixels (non-overlapping) hold the holes.
4. Each hole's edges are reduced to those on their convex hull (outliers can only lie inside a
   hole: nothing is seen through the nail) and fitted with an ellipse, algebraic then geometric.
5. Where 3-4 find no hole of the expected size (a nearly black nail, whose noise edges outnumber
   a hole's), the holes are taken as the band's bright spots instead
   (:mod:`navigation.recovery.hole_spots`), their outlines through the same fit and size check;
   if that fails too, the refusal is step 3-4's.
6. The holes are ordered from the tip: the tip's side is the one whose band, past the holes, is
   brighter (no metal), not the band end nearer to them (the band's contours can run on past
   the tip along bone edges, which once swapped the two holes' names).

The thresholds are :class:`models.recovery_settings.HoleDetection`.  Both the ``frontoparallel``
method and the ``model`` method's starting poses use these detectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from models.nail import NailDesign
from models.recovery_settings import HoleDetection
from navigation.recovery.ellipse import Ellipse, fit_ellipse
from navigation.recovery.hole_spots import bright_spot_outlines, medial_profile
from navigation.recovery.result import RecoveryRefused

__all__ = ["NailBand", "detect_holes", "find_nail_band", "hole_tilt_deg"]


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


def gradient_noise(gx: np.ndarray, gy: np.ndarray, lit: np.ndarray) -> float:
    """The median gradient magnitude over the lit pixels: in a shot that is mostly smooth
    background it is the noise's, and the image chain's gain (grey levels per quantum, the bit
    depth, the brightness control, the gamma) scales it as it scales the edges, so thresholds
    in its units hold whatever the chain."""
    magnitude = np.hypot(gx, gy)[lit]
    noise = float(np.median(magnitude)) if magnitude.size else 0.0
    return noise if noise > 0.0 else 1.0


def _edges(values: np.ndarray, s: HoleDetection) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(edge points (N, 2) x/y, gradient (N, 2), smoothed sqrt image in units of the gradient
    noise); Canny's thresholds are in units of :func:`gradient_noise`."""
    root = cv2.sqrt(cv2.max(np.asarray(values, dtype=np.float32), 0.0))
    smooth = cv2.GaussianBlur(root, (0, 0), s.edge_sigma_px)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    noise = gradient_noise(gx, gy, root > 0)
    smooth = smooth / np.float32(noise)
    scale = 16.0 / noise  # Canny takes int16 gradients: 16 steps per noise unit
    gx16, gy16 = (np.clip(np.rint(g * scale), -32768, 32767).astype(np.int16) for g in (gx, gy))
    edges = cv2.Canny(gx16, gy16, s.canny_low * 16.0, s.canny_high * 16.0, L2gradient=True)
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
    points: np.ndarray,
    gradient: np.ndarray,
    smooth: np.ndarray,
    width_range_px: tuple,
    settings: HoleDetection | None = None,
) -> NailBand:
    """The nail band by a (theta, rho, width) Hough transform with gradient polarity."""
    s = settings or HoleDetection()
    min_votes = s.min_band_votes
    magnitude = np.hypot(gradient[:, 0], gradient[:, 1])
    keep = magnitude > 0
    points, gradient, magnitude = points[keep], gradient[keep], magnitude[keep]
    if len(points) < 2 * min_votes:
        raise RecoveryRefused("no nail band found: too few edges in the shot")
    unit = gradient / magnitude[:, None]
    w_lo, w_hi = int(np.floor(width_range_px[0])), int(np.ceil(width_range_px[1]))
    widths = np.arange(w_lo, w_hi + 1)
    rho_max = int(np.ceil(np.hypot(*smooth.shape))) + 2
    n_bins = 2 * rho_max + w_hi + 2
    cos_tol = np.cos(np.radians(s.gradient_tolerance_deg))
    thetas = np.radians(np.arange(0.0, 180.0, s.theta_step_deg))
    near, far = _polar_votes(points, unit, thetas, n_bins, rho_max, cos_tol)
    near, far = _smooth3(near), _smooth3(far)  # darker / brighter at larger rho
    n = n_bins - w_hi - 1
    candidates = []
    # score[w, r] = min(near[r], far[r + w]): both contour lines must be there, so only the
    # rho bins whose near line alone has the votes can score
    for i, theta in enumerate(thetas):
        rows = np.flatnonzero(near[i, :n] >= min_votes)
        if rows.size == 0:
            continue
        score = np.minimum(near[i, rows][None, :], far[i, rows[None, :] + widths[:, None]])
        best = np.argsort(score, axis=None, kind="stable")[-3:]
        for wi, k in zip(*np.unravel_index(best, score.shape), strict=True):
            if score[wi, k] >= min_votes:
                votes = int(score[wi, k])
                candidates.append((votes, theta, int(rows[k]) - rho_max, int(widths[wi])))
    candidates.sort(key=lambda c: -c[0])
    for votes, theta, rho_near, width in candidates[:40]:
        band = _refine_band(points, unit, theta, rho_near, width, votes, s.gradient_tolerance_deg)
        if band is None:
            continue
        inside, outside = _band_darkness(smooth, band)
        if inside < s.darkness_ratio * outside:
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


def _refine_band(points, unit, theta, rho_near, width, votes, tolerance_deg) -> NailBand | None:
    """Fit both contours as quadratics across the nail's direction (the nail bends), shrinking
    the inlier band from 10 to 2.5 px around them; the extent is that of their inliers."""
    normal = np.array([np.cos(theta), np.sin(theta)])
    direction = np.array([-normal[1], normal[0]])
    t, s = points @ direction, points @ normal
    along = unit @ normal
    cos_tol = np.cos(np.radians(3 * tolerance_deg))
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
    points: np.ndarray, band: NailBand, count: int, window_px: float, min_edges: int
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
        if counts[i] < min_edges:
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


def _hull_points(points: np.ndarray, tolerance_px: float) -> np.ndarray:
    """Edge points on (within ``tolerance_px`` of) the convex hull of ``points``."""
    hull = cv2.convexHull(points.astype(np.float32))
    distance = np.array([cv2.pointPolygonTest(hull, (float(x), float(y)), True) for x, y in points])
    return points[distance < tolerance_px]


def detect_holes(
    values: np.ndarray, K: npt.ArrayLike, nail: NailDesign, settings: HoleDetection | None = None
) -> tuple[NailBand, list[Ellipse]]:
    """The nail band and one ellipse per design hole, most distal first (px).

    ``values`` is the undistorted shot (:func:`navigation.recovery.imaging.undistorted`).
    Raises :class:`RecoveryRefused` when the band or a hole is not found.
    """
    s = settings or HoleDetection()
    K = np.asarray(K, dtype=np.float64)
    nail = _as_design(nail)
    points, gradient, smooth = _edges(values, s)
    f = float(K[0, 0] + K[1, 1]) / 2
    width_range = (
        f * nail.diameter_mm / s.depth_range_mm[1],
        f * nail.diameter_mm / s.depth_range_mm[0],
    )
    band = find_nail_band(points, gradient, smooth, width_range, s)
    scale = band.width_px / nail.diameter_mm  # px per mm at the nail
    expected = float(np.mean([h.diameter_mm for h in nail.holes]) * scale)
    ellipses = _hole_ellipses(points, smooth, band, len(nail.holes), expected, s)
    t = np.array([np.array(e.centre_px) @ band.direction for e in ellipses])
    order = np.argsort(t if _tip_at_low(smooth, band, t, nail, scale, s) else -t)
    return band, [ellipses[i] for i in order]


def _hole_ellipses(
    points: np.ndarray,
    smooth: np.ndarray,
    band: NailBand,
    count: int,
    expected_px: float,
    s: HoleDetection,
) -> list[Ellipse]:
    """The ``count`` holes' ellipses from the edge windows (steps 3-4 of the module doc), or,
    where they hold no hole of the expected size, from the band's bright spots (step 5)."""
    try:
        windows = _hole_windows(points, band, count, band.width_px, s.min_hole_edges)
        if len(windows) < count:
            raise RecoveryRefused(
                f"found {len(windows)} hole(s) along the nail, the design has {count}"
            )
        outlines = [_hull_points(_largest_component(p), s.hull_tolerance_px) for p in windows]
        return _outline_ellipses(outlines, expected_px, s)
    except RecoveryRefused as by_edges:
        # a nearly black nail: noise edges outnumber the holes'; the bright spots remain
        spots = bright_spot_outlines(smooth, band, count, expected_px, s.spots)
        if len(spots) < count:
            raise
        try:
            return _outline_ellipses(spots, expected_px, s)
        except RecoveryRefused:
            raise by_edges from None


def _tip_at_low(
    smooth: np.ndarray,
    band: NailBand,
    t_holes: np.ndarray,
    nail: NailDesign,
    scale: float,
    s: HoleDetection,
) -> bool:
    """Whether the nail's tip lies toward lower along-axis coordinates ``t_holes`` (px) than the
    holes; ``scale`` is px per mm at the nail.

    Past the most distal hole by ``s.tip_clear_mm`` more than its distance from the tip there
    is no nail, and past the most proximal hole by as much there is (or the image ends): the
    side whose band is brighter there is the tip's.  Where a side leaves the image, the tip is
    the band end nearer to the holes (the band's extent can run on past the tip along bone
    edges, so this is the second choice)."""
    to_tip = min(h.distance_from_tip_mm for h in nail.holes)
    near, far = (to_tip + clear for clear in s.tip_clear_mm)
    steps = np.linspace(near * scale, far * scale, 16)
    fraction = s.spots.central_fraction
    low = medial_profile(smooth, band, t_holes.min() - steps, fraction)
    high = medial_profile(smooth, band, t_holes.max() + steps, fraction)
    if np.any(np.isfinite(low)) and np.any(np.isfinite(high)):
        return bool(np.nanmean(low) > np.nanmean(high))
    lo, hi = band.extent_px
    return bool(np.min(t_holes - lo) < np.min(hi - t_holes))


def _outline_ellipses(
    outlines: list[np.ndarray], expected_px: float, s: HoleDetection
) -> list[Ellipse]:
    """An ellipse fitted to each hole's outline points, checked against a hole's expected
    diameter ``expected_px`` at the nail's depth."""
    ellipses = []
    for selected in outlines:
        if len(selected) < s.min_hole_edges:
            raise RecoveryRefused(f"a hole has only {len(selected)} edge pixels on its hull")
        try:
            ellipse = fit_ellipse(selected)
        except ValueError as error:
            raise RecoveryRefused(f"hole ellipse fit failed: {error}") from error
        if abs(2 * ellipse.major_px - expected_px) > s.diameter_tolerance * expected_px:
            raise RecoveryRefused(
                f"a hole candidate is {2 * ellipse.major_px:.1f} px across where a hole at the "
                f"nail's depth is {expected_px:.1f} px: not a hole"
            )
        ellipses.append(ellipse)
    return ellipses


def hole_tilt_deg(
    axis_ratio: float, nail: NailDesign, diameter_mm: float, factor: float = 0.5
) -> float:
    """Tilt (deg) of a through-hole's axis from the ray that narrows it to ``axis_ratio``.

    Solves ``cos a - k sin a = axis_ratio`` with ``k = factor * L / d``, ``L`` the nail's
    diameter (the hole's length), ``d`` the hole's and ``factor``
    (``HoleDetection.outline_tilt_factor``) the effective share of ``L``: the edge sits at half
    contrast, where one wall of the cannulated nail still lets some through.
    """
    ratio = float(np.clip(axis_ratio, 0.0, 1.0))
    k = factor * nail.diameter_mm / diameter_mm
    g = lambda a: np.cos(a) - k * np.sin(a) - ratio  # noqa: E731
    if g(0.0) <= 0.0:
        return 0.0
    top = np.arctan2(1.0, k)  # where the outline closes (ratio 0)
    return float(np.degrees(brentq(g, 0.0, top)))
