"""Ellipse fitting for hole contours: algebraic (direct least squares) then geometric refinement.

Yaniv & Joskowicz (seed 001, §3.2) fit each hole with "a non-linear geometric least squares
method initialized with the estimate computed using an algebraic least squares method".  Here the
algebraic fit is OpenCV's direct (Fitzgibbon) fit and the geometric one minimises the true
orthogonal point-to-ellipse distances with ``scipy.optimize.least_squares``; the foot points are
found by Newton's method on the ellipse parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

__all__ = [
    "Ellipse",
    "fit_ellipse",
    "fit_ellipse_algebraic",
    "orthogonal_distances",
    "orthogonal_jacobian",
]

MIN_POINTS = 6


@dataclass(frozen=True)
class Ellipse:
    """An image ellipse, pixels: centre, semi-axes ``major >= minor`` and the major axis angle.

    ``angle_rad`` is the direction of the major axis from image +x toward image +y (rows), in
    [0, pi).  ``residual_px`` is the RMS orthogonal distance of the fitted points (0 if unknown).
    """

    centre_px: tuple[float, float]
    major_px: float
    minor_px: float
    angle_rad: float
    residual_px: float = 0.0
    n_points: int = 0

    @property
    def axis_ratio(self) -> float:
        """minor / major: 1 for a circle (the hole's circularity)."""
        return self.minor_px / self.major_px

    @property
    def mean_diameter_px(self) -> float:
        return self.major_px + self.minor_px

    @property
    def major_direction(self) -> np.ndarray:
        return np.array([np.cos(self.angle_rad), np.sin(self.angle_rad)])

    @property
    def minor_direction(self) -> np.ndarray:
        return np.array([-np.sin(self.angle_rad), np.cos(self.angle_rad)])


def _canonical(cx: float, cy: float, a: float, b: float, phi: float) -> tuple:
    a, b = abs(a), abs(b)
    if b > a:
        a, b, phi = b, a, phi + np.pi / 2
    return cx, cy, a, b, float(np.mod(phi, np.pi))


def fit_ellipse_algebraic(points_px: npt.ArrayLike) -> Ellipse:
    """Direct algebraic least-squares ellipse (``cv2.fitEllipseDirect``) of (N, 2) points."""
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    if len(pts) < MIN_POINTS:
        raise ValueError(f"an ellipse fit needs at least {MIN_POINTS} points, got {len(pts)}")
    (cx, cy), (w, h), angle_deg = cv2.fitEllipseDirect(pts.astype(np.float32))
    cx, cy, a, b, phi = _canonical(cx, cy, w / 2, h / 2, np.radians(angle_deg))
    if not np.all(np.isfinite([cx, cy, a, b, phi])) or b <= 0:
        raise ValueError("the algebraic ellipse fit failed (degenerate points)")
    return Ellipse((cx, cy), a, b, phi, 0.0, len(pts))


def _foot_parameters(params, points_px, iterations: int) -> tuple[tuple, np.ndarray, tuple]:
    """Ellipse parameters, the foot-point parameter ``t`` (N,) and the points in the ellipse's
    axes (u, v)."""
    cx, cy, a, b, phi = (float(p) for p in params)
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = pts[:, 0] - cx, pts[:, 1] - cy
    u, v = c * dx + s * dy, -s * dx + c * dy
    t = np.arctan2(a * v, b * u)
    for _ in range(iterations):  # Newton on d/dt |(a cos t, b sin t) - (u, v)|^2 / 2 = 0
        ct, st = np.cos(t), np.sin(t)
        g = (a * a - b * b) * st * ct - u * a * st + v * b * ct
        dg = (a * a - b * b) * (ct * ct - st * st) - u * a * ct - v * b * st
        dg = np.where(np.abs(dg) < 1e-12, 1e-12, dg)
        t = t - g / dg
    return (cx, cy, a, b, phi), t, (u, v)


def orthogonal_distances(
    params: npt.ArrayLike, points_px: npt.ArrayLike, iterations: int = 8
) -> np.ndarray:
    """Signed orthogonal distances (px, positive outside) of points from ellipse
    ``params = (cx, cy, a, b, phi)``."""
    (_, _, a, b, _), t, (u, v) = _foot_parameters(params, points_px, iterations)
    distance = np.hypot(u - a * np.cos(t), v - b * np.sin(t))
    outside = (u / a) ** 2 + (v / b) ** 2 > 1.0
    return np.where(outside, distance, -distance)


def orthogonal_jacobian(
    params: npt.ArrayLike, points_px: npt.ArrayLike, iterations: int = 8
) -> np.ndarray:
    """(N, 5) derivatives of :func:`orthogonal_distances` with respect to ``(cx, cy, a, b, phi)``.

    At the foot point ``x(t) = c + R(phi) (a cos t, b sin t)`` the signed distance is
    ``n . (p - x(t))`` with ``n`` the outward unit normal; ``t`` is stationary there, so the
    derivative is ``-n . dx/dparam`` at fixed ``t``.
    """
    (_, _, a, b, phi), t, _ = _foot_parameters(params, points_px, iterations)
    ct, st = np.cos(t), np.sin(t)
    nu, nv = b * ct, a * st  # outward normal in the ellipse's axes (gradient of the implicit form)
    norm = np.hypot(nu, nv)
    norm = np.where(norm > 0, norm, 1.0)
    nu, nv = nu / norm, nv / norm
    c, s = np.cos(phi), np.sin(phi)
    nx, ny = c * nu - s * nv, s * nu + c * nv  # in the image
    # d x / d phi = R'(phi) (a cos t, b sin t): in the ellipse's axes (-b sin t, a cos t)
    d_phi = nu * (-b * st) + nv * (a * ct)
    return -np.column_stack([nx, ny, nu * ct, nv * st, d_phi])


def fit_ellipse(points_px: npt.ArrayLike) -> Ellipse:
    """Algebraic fit refined by geometric (orthogonal-distance) least squares, (N, 2) points."""
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    start = fit_ellipse_algebraic(pts)
    x0 = np.array([*start.centre_px, start.major_px, start.minor_px, start.angle_rad])
    if np.isclose(x0[2], x0[3], rtol=1e-6):
        x0[2] *= 1.0 + 1e-4  # keep the angle identifiable
    solution = least_squares(
        lambda p: orthogonal_distances(p, pts),
        x0,
        jac=lambda p: orthogonal_jacobian(p, pts),
        method="lm",
    )
    cx, cy, a, b, phi = _canonical(*solution.x)
    residual = float(np.sqrt(np.mean(orthogonal_distances((cx, cy, a, b, phi), pts) ** 2)))
    return Ellipse((float(cx), float(cy)), float(a), float(b), phi, residual, len(pts))
