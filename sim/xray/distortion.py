"""The image intensifier's distortion as the twin applies it (ground truth, not an estimate).

In the detector plane, relative to the principal point, a point at radius ``r`` moves outward by
``pincushion_rim_mm * (r / R)^3`` (pincushion) and along the circle by
``s_distortion_rim_mm * (r / R)^3`` (S-distortion), ``R`` being half the detector width.  In
complex form, ``w = z (1 + c |z|^2)`` with ``c = k + i s``: the map keeps the direction of ``z``
up to the rotation of ``1 + c |z|^2``, so its inverse is a one-dimensional equation for ``|z|``,
``|z| |1 + c |z|^2| = |w|``, solved by Newton's method to rounding, then ``z = w / (1 + c |z|^2)``.
"""

from __future__ import annotations

import numpy as np

from models.carm import CArm

_MAX_ITERATIONS = 20  # Newton on |z|: 4-5 reach rounding on this C-arm


def _coefficients(carm: CArm) -> tuple[float, float]:
    """(radial, tangential) cubic coefficients in normalised coordinates (x = X / Z)."""
    rim = (carm.detector_width_mm / 2) / carm.source_to_image_mm  # rim radius, normalised
    scale = 1.0 / carm.source_to_image_mm  # mm in the detector plane -> normalised
    return carm.pincushion_rim_mm * scale / rim**3, carm.s_distortion_rim_mm * scale / rim**3


def distort(carm: CArm, xy: np.ndarray) -> np.ndarray:
    """Ideal normalised coordinates (N, 2) -> where the intensifier shows them (N, 2)."""
    k, s = _coefficients(carm)
    r2 = np.sum(xy * xy, axis=-1, keepdims=True)
    rotated = np.stack([-xy[..., 1], xy[..., 0]], axis=-1)
    return xy * (1.0 + k * r2) + rotated * (s * r2)


def undistort(carm: CArm, xy_d: np.ndarray) -> np.ndarray:
    """Distorted normalised coordinates (N, 2) -> the ideal ones (inverse of :func:`distort`)."""
    k, s = _coefficients(carm)
    c = complex(k, s)
    xy_d = np.asarray(xy_d, dtype=float)
    w = xy_d[..., 0] + 1j * xy_d[..., 1]
    rho = np.abs(w)
    r = rho.copy()  # |z|, from the distorted radius
    for _ in range(_MAX_ITERATIONS):
        q = 1.0 + c * r * r
        m = np.abs(q)
        slope = m + 2.0 * r * r * np.real(np.conj(q) * c) / m  # d(r |q|) / dr
        step = (r * m - rho) / slope
        r -= step
        if np.max(np.abs(step), initial=0.0) <= 1e-16:
            break
    z = w / (1.0 + c * r * r)
    return np.stack([z.real, z.imag], axis=-1)
