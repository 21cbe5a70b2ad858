"""Seed 000's "tool curve" method (§IV.A, §VI.B): the tilt of a hole from its projected area.

Pre-operatively the nail design is imaged with the hole axis tilted by known angles away from the
ray and the projected hole area is measured (``sim/procedure/tool_curve.py``); a quadratic
``area = a + b*angle + c*angle^2`` is fitted: the *tool curve*.  Intra-operatively
:func:`hole_areas` segments the bright holes inside the dark nail band, and the curve is read
backwards: area -> tilt magnitude.

What one lateral shot gives, per hole:

- the tilt magnitude ``phi`` between the hole axis and the ray through the hole's centre, from the
  area through the curve;
- the tilt direction: a round hole seen obliquely shrinks along the tilt, so the axis tilts *about*
  the ellipse's major axis (the minor axis gives the direction in which it leans);
- NOT the tilt sign: tilting by +phi or -phi about the major axis gives the same ellipse, so the
  area and the ellipse cannot tell them apart.  :class:`ToolcurveRecoverer` returns the ``sign``
  it was built with (default +1, about the canonical major axis, see :func:`_major_axis_xray`)
  with ``quality["sign_ambiguous"] = 1.0`` whenever ``phi`` is above the settings'
  ``sign_ambiguous_below_deg``; one built with ``sign=-1`` gives the mirror candidate, and
  ``refuse_ambiguous`` (the default, as guidance needs one axis) refuses such a shot.
- the hole centre: the ellipse centre back-projected at the depth ``z = f * d_nail / w_px`` from the
  nail's apparent width.

The intensifier's distortion (a few px) is not corrected here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from models.nail import NailDesign
from models.recovery_settings import ShotChecks, ToolcurveSettings
from navigation.geometry import Axis
from navigation.recovery.imaging import ImagingSetup
from navigation.recovery.recoverer import check_design, run_guarded
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused

METHOD = "toolcurve"


@dataclass(frozen=True)
class HoleBlob:
    """One segmented hole: ellipse centre (u, v) px, area px^2, full axes px, major-axis angle."""

    centre_px: tuple[float, float]
    area_px: float
    major_px: float
    minor_px: float
    major_angle_rad: float  # image angle of the major axis (from +u toward +v), in [0, pi)
    fill: float  # blob area / ellipse area
    band_width_px: float  # the nail's apparent width (half level) around the hole


@dataclass(frozen=True)
class NailBand:
    """The nail band: unit direction (u, v) toward the tip, tip point px, apparent width px."""

    direction: np.ndarray
    tip_px: np.ndarray
    width_px: float
    across: np.ndarray  # unit (u, v) across the band


@dataclass(frozen=True)
class ToolCurve:
    """``area_px = a + b*angle_deg + c*angle_deg^2`` over ``[lo_deg, hi_deg]``, decreasing."""

    coefficients: tuple[float, float, float]
    lo_deg: float
    hi_deg: float

    def area(self, angle_deg: float | np.ndarray) -> float | np.ndarray:
        a, b, c = self.coefficients
        return a + b * np.asarray(angle_deg) + c * np.asarray(angle_deg) ** 2

    @classmethod
    def fit(cls, angles_deg: np.ndarray, areas_px: np.ndarray) -> ToolCurve:
        """Least-squares quadratic through (angle, area); ValueError if it is not decreasing."""
        angles_deg, areas_px = np.asarray(angles_deg, float), np.asarray(areas_px, float)
        c, b, a = np.polyfit(angles_deg, areas_px, 2)
        curve = cls(
            (float(a), float(b), float(c)), float(angles_deg.min()), float(angles_deg.max())
        )
        grid = np.linspace(curve.lo_deg, curve.hi_deg, 200)
        if np.any(np.diff(curve.area(grid)) >= 0.0):
            raise ValueError("the tool curve is not decreasing over its range")
        return curve

    def angle_from_area(self, area_px: float, tolerance: float = 0.05) -> float:
        """Tilt (deg) whose area is ``area_px``: clipped within ``tolerance`` (a fraction of the
        curve's span) beyond its range, refused further out."""
        top, bottom = float(self.area(self.lo_deg)), float(self.area(self.hi_deg))
        span = top - bottom
        if area_px > top + tolerance * span or area_px < bottom - tolerance * span:
            raise RecoveryRefused(
                f"hole area {area_px:.0f} px^2 outside the tool curve's "
                f"[{bottom:.0f}, {top:.0f}] px^2 ({self.lo_deg:g}-{self.hi_deg:g} deg)"
            )
        if area_px >= top:
            return self.lo_deg
        if area_px <= bottom:
            return self.hi_deg
        a, b, c = self.coefficients
        roots = np.roots([c, b, a - area_px]) if c != 0.0 else np.array([(area_px - a) / b])
        roots = roots[np.isreal(roots)].real
        inside = roots[(roots >= self.lo_deg - 1e-9) & (roots <= self.hi_deg + 1e-9)]
        return float(np.clip(inside[0], self.lo_deg, self.hi_deg))


def nail_band(
    smooth: np.ndarray, settings: ToolcurveSettings | None = None
) -> tuple[np.ndarray, NailBand]:
    """The filled nail-band mask (bool) and its geometry; RecoveryRefused if there is none or
    it is shorter than ``settings.min_nail_aspect`` times its width.

    The nail is the darkest class inside the exposed field (:func:`exposed_field`): the dark
    side of Otsu's split of the field's log levels, capped at ``dark_fraction`` of its median
    (titanium is near black on a hard shot without scatter); where that holds no band (scatter
    and glare lift the nail to a fraction of the bone's level), the dark side of Otsu's split
    within that dark side.
    """
    s = settings or ToolcurveSettings()
    field = exposed_field(smooth, s)
    values = smooth[field]
    first = _otsu_level(values)
    darker = values[values < first]
    levels = [min(first, s.dark_fraction * float(np.median(values)))]
    levels += [_otsu_level(darker)] if darker.size else []
    refusal = RecoveryRefused("no nail band: nothing dark in the shot")
    for level in levels:
        try:
            return _band_below(smooth, field, level, s.min_nail_aspect)
        except RecoveryRefused as exc:
            refusal = exc
    raise refusal


def exposed_field(smooth: np.ndarray, settings: ToolcurveSettings | None = None) -> np.ndarray:
    """The intensifier's exposed field (bool, the shot's shape): the convex hull of the largest
    region brighter than ``field_level`` of the shot's 99th percentile, less a margin of
    ``field_margin_px`` (its edge is soft); the whole shot where the field fills it."""
    s = settings or ToolcurveSettings()
    lit = (smooth > s.field_level * np.percentile(smooth, 99)).astype(np.uint8)
    contours, _ = cv2.findContours(lit, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        raise RecoveryRefused("no exposed field: the shot is dark")
    hull = cv2.convexHull(max(contours, key=cv2.contourArea))  # of the outline: fast
    field = np.zeros_like(lit)
    cv2.fillConvexPoly(field, hull, 1)
    size = 2 * round(s.field_margin_px) + 1
    return cv2.erode(field, np.ones((size, size), np.uint8)).astype(bool)  # borders stay


def _otsu_level(values: np.ndarray) -> float:
    """Otsu's split of ``values`` (> -1) on a log scale, as a level of ``values``."""
    logs = np.log1p(values.astype(np.float32))
    lo, hi = float(logs.min()), float(logs.max())
    if hi <= lo:
        return float(values.max())
    scaled = ((logs - lo) / (hi - lo) * 255.0).astype(np.uint8).reshape(-1, 1)
    threshold, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(np.exp(lo + threshold / 255.0 * (hi - lo)) - 1.0)


def _band_below(
    smooth: np.ndarray, field: np.ndarray, level: float, min_aspect: float
) -> tuple[np.ndarray, NailBand]:
    """The largest region of ``field`` darker than ``level``, filled, as a nail band; its tip is
    the band end farther inside the field (the other end leaves it)."""
    dark = (field & (smooth < level)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    if count < 2:
        raise RecoveryRefused("no nail band: nothing dark in the shot")
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    band = (labels == largest).astype(np.uint8)
    contours, _ = cv2.findContours(band, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(band)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    vs, us = np.nonzero(filled)
    if us.size < 100:
        raise RecoveryRefused("no nail band: the dark region is too small")
    pts = np.column_stack([us, vs]).astype(float)
    mean = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
    axis = vt[0]
    s = (pts - mean) @ axis
    width = _median_width(filled.astype(bool), vt[1])
    length = float(np.ptp(s))
    if width < 3.0 or length < min_aspect * width:
        raise RecoveryRefused(f"no nail band: the dark region is {length:.0f}x{width:.0f} px")
    inside = cv2.distanceTransform(np.pad(field, 1).astype(np.uint8), cv2.DIST_L2, 5)[1:-1, 1:-1]
    ends = [mean + axis * s.min(), mean + axis * s.max()]
    margin = [_depth_at(inside, e) for e in ends]
    if max(margin) < 3.0:
        raise RecoveryRefused("no nail tip in the shot: the band crosses it")
    tip = ends[int(np.argmax(margin))]
    direction = (tip - mean) / np.linalg.norm(tip - mean)
    return filled.astype(bool), NailBand(direction, tip, width, vt[1])


def _depth_at(inside: np.ndarray, point_px: np.ndarray) -> float:
    """Distance (px) from ``point_px`` (u, v) to the field's edge (0 outside the shot)."""
    u, v = round(float(point_px[0])), round(float(point_px[1]))
    h, w = inside.shape
    return float(inside[v, u]) if 0 <= u < w and 0 <= v < h else 0.0


def _median_width(mask: np.ndarray, across: np.ndarray, near_px=None, reach_px=60.0) -> float:
    """Median extent (px) of a filled band ``mask`` along ``across`` (unit), per 1-px station;
    only stations within ``reach_px`` of the point ``near_px`` (u, v) when it is given."""
    vs, us = np.nonzero(mask)
    pts = np.column_stack([us, vs]).astype(float)
    along = np.array([across[1], -across[0]])
    if near_px is not None:
        pts = pts[np.abs((pts - np.asarray(near_px, float)) @ along) <= reach_px]
    stations = np.round(pts @ along).astype(int)
    t = pts @ across
    order = np.argsort(stations, kind="stable")
    stations, t = stations[order], t[order]
    _, starts = np.unique(stations, return_index=True)
    ends = np.append(starts[1:], len(t))
    widths = [np.ptp(t[i:j]) + 1.0 for i, j in zip(starts, ends, strict=True)]
    return float(np.median(widths))


def hole_areas(
    image: np.ndarray, settings: ToolcurveSettings | None = None
) -> tuple[list[HoleBlob], NailBand]:
    """The bright hole-like blobs enclosed by the dark nail band, most distal first.

    A hole pixel is inside the filled band and brighter than the metal's median level plus
    ``settings.hole_level`` of its rise to the median level just outside the band.  Blobs
    touching the band's outline or smaller than ``settings.min_hole_area_px`` are dropped; each
    blob's ``fill`` says how elliptic it is.
    """
    s = settings or ToolcurveSettings()
    smooth = cv2.GaussianBlur(image.astype(np.float32), (0, 0), s.smooth_sigma_px)
    filled, band = nail_band(smooth, s)
    band_u8 = filled.astype(np.uint8)
    ring = cv2.dilate(band_u8, np.ones((15, 15), np.uint8)) & ~cv2.dilate(
        band_u8, np.ones((5, 5), np.uint8)
    )
    outside = float(np.median(smooth[ring.astype(bool)]))
    metal = float(np.median(smooth[filled]))
    level = metal + s.hole_level * (outside - metal)
    # The apparent width at that level (the dark mask misses the rod's thin edges).
    near = cv2.dilate(band_u8, np.ones((9, 9), np.uint8)).astype(bool)
    half = (near & (smooth < level)).astype(np.uint8)
    contours, _ = cv2.findContours(half, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(half, [max(contours, key=cv2.contourArea)], -1, 1, thickness=cv2.FILLED)
    half = half.astype(bool)
    inner = cv2.erode(band_u8, np.ones((3, 3), np.uint8)).astype(bool)
    bright = (inner & (smooth > level)).astype(np.uint8)
    contours, _ = cv2.findContours(bright, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    blobs = []
    for contour in contours:
        area = float(cv2.contourArea(contour)) + 0.5 * len(contour)  # pixel-count area
        if area < s.min_hole_area_px or len(contour) < 5:
            continue
        (cu, cv), (d1, d2), angle_deg = cv2.fitEllipse(contour)
        major, minor = max(d1, d2), min(d1, d2)
        major_angle = np.radians(angle_deg + (90.0 if d2 > d1 else 0.0)) % np.pi
        ellipse_area = np.pi * major * minor / 4.0
        fill = area / ellipse_area if ellipse_area > 0 else 0.0
        if minor < 2.0 or major > band.width_px:
            continue
        width = _median_width(half, band.across, (cu, cv))
        blobs.append(HoleBlob((cu, cv), area, major, minor, float(major_angle), float(fill), width))
    blobs.sort(key=lambda b: float(np.dot(band.tip_px - np.array(b.centre_px), band.direction)))
    return blobs, band


def _major_axis_xray(K: np.ndarray, centre_px, angle_rad: float, ray: np.ndarray) -> np.ndarray:
    """The back-projected major axis at the hole, unit and perpendicular to ``ray``.

    Canonical orientation: the image direction (cos a, sin a) with a in [0, pi).
    """
    Kinv = np.linalg.inv(K)
    u, v = centre_px
    step = Kinv @ [u + np.cos(angle_rad), v + np.sin(angle_rad), 1.0] - Kinv @ [u, v, 1.0]
    step -= ray * np.dot(step, ray)
    return step / np.linalg.norm(step)


@dataclass(frozen=True)
class ToolcurveRecoverer:
    """Seed 000's tool-curve method for one nail design and its pre-operative database.

    ``tool_curve`` is one curve for every hole or one per hole name (the database measures each
    hole separately; the hole near the tip shrinks more slowly); ``sign`` picks one of the two
    mirror candidates (see the module docstring).  Quality per hole: ``tilt_deg`` (from the ray
    through the hole), ``area_px``, ``fill``, ``sign_ambiguous``, ``depth_mm``.  The
    intensifier's distortion is not corrected (seed 000 does not).
    """

    nail: NailDesign
    tool_curve: ToolCurve | Mapping[str, ToolCurve]
    settings: ToolcurveSettings = field(default_factory=ToolcurveSettings)
    checks: ShotChecks = field(default_factory=ShotChecks)
    sign: int = 1
    method: str = METHOD

    def __post_init__(self) -> None:
        check_design(self.nail)
        if self.sign not in (1, -1):
            raise ValueError(f"sign must be +1 or -1, got {self.sign}")

    def recover(self, image: np.ndarray, imaging: ImagingSetup) -> Recovery:
        """Each distal hole's axis in ``xray`` from one shot, or a refusal with its reason."""
        K = np.asarray(imaging.K, float)
        return run_guarded(self.method, image, imaging, self.checks, lambda: self._solve(image, K))

    def _solve(self, image: np.ndarray, K: np.ndarray) -> Recovery:
        s, nail = self.settings, self.nail
        blobs, band = hole_areas(image, s)
        holes = _hole_blobs(blobs, len(nail.holes), s.min_fill)
        estimates, ambiguous = [], False
        for hole, blob in zip(nail.holes, holes, strict=True):
            curve = self.tool_curve
            hole_curve = curve[hole.name] if isinstance(curve, Mapping) else curve
            tilt_deg = hole_curve.angle_from_area(blob.area_px, s.curve_tolerance)
            hole_ambiguous = tilt_deg > s.sign_ambiguous_below_deg
            ambiguous |= hole_ambiguous
            estimates.append(
                _hole_estimate(hole.name, blob, tilt_deg, K, nail, self.sign, hole_ambiguous)
            )
        if s.refuse_ambiguous and ambiguous:
            raise RecoveryRefused("sign ambiguous: +tilt and -tilt give the same hole area")
        return Recovery(
            self.method,
            "ok",
            tuple(estimates),
            quality={"sign_ambiguous": float(ambiguous), "nail_width_px": band.width_px},
        )


def _hole_blobs(blobs: list[HoleBlob], wanted: int, min_fill: float) -> list[HoleBlob]:
    """The design's number of elliptic blobs (the largest, in band order), or a refusal."""
    holes = [b for b in blobs if b.fill >= min_fill]
    if len(blobs) > len(holes) and len(holes) < wanted:
        raise RecoveryRefused(
            f"non-elliptic blobs: {len(blobs) - len(holes)} of {len(blobs)} fill less "
            f"than {min_fill:.0%} of their ellipse"
        )
    if len(holes) < wanted:
        raise RecoveryRefused(f"found {len(holes)} holes in the nail band, the design has {wanted}")
    if len(holes) > wanted:  # keep the largest, in band order
        keep = sorted(holes, key=lambda b: -b.area_px)[:wanted]
        holes = [b for b in holes if b in keep]
    return holes


def _hole_estimate(
    name: str,
    blob: HoleBlob,
    tilt_deg: float,
    K: np.ndarray,
    nail: NailDesign,
    sign: int,
    ambiguous: bool,
) -> HoleEstimate:
    """The hole's axis: the ray through the blob's centre at the nail band's depth, turned by
    ``sign * tilt_deg`` about the back-projected major axis."""
    ray = np.linalg.inv(K) @ [blob.centre_px[0], blob.centre_px[1], 1.0]
    depth = K[0, 0] * nail.diameter_mm / blob.band_width_px
    point = ray * depth / ray[2]
    ray = ray / np.linalg.norm(ray)
    major = _major_axis_xray(K, blob.centre_px, blob.major_angle_rad, ray)
    direction = Rotation.from_rotvec(major * sign * np.radians(tilt_deg)).apply(ray)
    quality = {
        "tilt_deg": tilt_deg,
        "area_px": blob.area_px,
        "fill": blob.fill,
        "sign_ambiguous": float(ambiguous),
        "depth_mm": float(depth),
    }
    return HoleEstimate(name, Axis(point, direction), quality)
