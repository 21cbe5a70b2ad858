"""Intensity fit of one nail piece around a hole: the region of interest and a Levenberg-Marquardt
solver over the piece's 6-DOF pose and a smooth background.

In the region of interest (ROI) around a hole the expected counts of pixel ``(u, v)`` are

    m(u, v) = exp(P(u, v)) * G_sigma * exp(-mu * L(u, v; pose))

with ``L`` the ray's length through the nail piece minus its hole
(:func:`navigation.recovery.projection.piece_lengths`), ``mu`` the nail's attenuation less that
of the marrow it displaces (1/mm), ``P`` a polynomial background of log-counts and ``G_sigma``
the detector's Gaussian blur (px).  Residuals are taken in square-root counts, where the
Poisson noise has a constant variance.  The Jacobian is exact: the blur is linear, so the pose
columns are the blurred ``-mu T dL/dpose`` (``T = exp(-mu L)``), and the background columns are
``m / 2`` times the basis.

The solver is Levenberg-Marquardt on the normal equations (12 or so unknowns, some 10^4
pixels), with the pose updated on the manifold: ``R <- exp(omega) R``, ``p <- p + tau`` (``xray``
axes, rotation about the hole centre).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from navigation.recovery.projection import piece_lengths
from navigation.recovery.result import RecoveryRefused

__all__ = ["BACKGROUND_DEGREE", "PieceFit", "Roi", "fit_piece", "moved"]

BACKGROUND_DEGREE = 2
ROI_PAD_PX = 4  # box beyond the ROI's oriented rectangle: the blur's reach
MAX_ITERATIONS = 40
# stop when a step gains less than this many noise variances: the pose is then within a small
# fraction of its own statistical uncertainty (a cost 1 variance above the minimum is 1 sigma)
STOP_DECREASE_NOISE_VAR = 0.05


@dataclass(frozen=True)
class PieceModel:
    """The modelled nail piece: radii and half-length (mm), attenuation (1/mm), blur (px)."""

    nail_radius_mm: float
    half_length_mm: float
    hole_radius_mm: float
    mu_per_mm: float
    blur_sigma_px: float


class Roi:
    """The pixels around one hole: an oriented rectangle in an axis-aligned box.

    Parameters
    ----------
    values : (H, W) float array
        The (undistorted) shot, counts.
    K : (3, 3)
        Intrinsics, px.
    centre_px : (2,)
        Rectangle centre (u, v), px.
    along_px : (2,)
        Unit image direction along the nail.
    half_along_px, half_across_px : float
        Rectangle half-sizes, px.

    Raises
    ------
    RecoveryRefused
        When the box leaves the shot.
    """

    def __init__(
        self,
        values: np.ndarray,
        K: np.ndarray,
        centre_px: np.ndarray,
        along_px: np.ndarray,
        half_along_px: float,
        half_across_px: float,
    ) -> None:
        h, w = values.shape
        across = np.array([-along_px[1], along_px[0]])
        corners = np.array(
            [
                centre_px + a * half_along_px * along_px + b * half_across_px * across
                for a in (-1, 1)
                for b in (-1, 1)
            ]
        )
        u0, v0 = np.floor(corners.min(0)).astype(int) - ROI_PAD_PX
        u1, v1 = np.ceil(corners.max(0)).astype(int) + ROI_PAD_PX
        if u0 < 0 or v0 < 0 or u1 >= w or v1 >= h:
            raise RecoveryRefused("a hole's region of interest leaves the shot")
        self.box = (v0, v1 + 1, u0, u1 + 1)
        vv, uu = np.mgrid[v0 : v1 + 1, u0 : u1 + 1].astype(np.float64)
        rel = np.stack([uu - centre_px[0], vv - centre_px[1]], axis=-1)
        self.mask = (np.abs(rel @ along_px) <= half_along_px) & (
            np.abs(rel @ across) <= half_across_px
        )
        rays = np.linalg.solve(K, np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)]))
        self.dirs = np.ascontiguousarray((rays / np.linalg.norm(rays, axis=0)).T)  # (N, 3)
        self.shape = uu.shape
        scale = max(half_along_px, half_across_px)
        un, vn = (uu - centre_px[0]) / scale, (vv - centre_px[1]) / scale
        terms = [
            un**i * vn**j
            for i in range(BACKGROUND_DEGREE + 1)
            for j in range(BACKGROUND_DEGREE + 1 - i)
        ]
        self.basis = np.ascontiguousarray(np.stack([t[self.mask] for t in terms], axis=1))
        counts = values[v0 : v1 + 1, u0 : u1 + 1].astype(np.float64)
        self.sqrt_counts = np.sqrt(np.maximum(counts, 0.0))
        self.observed = self.sqrt_counts[self.mask]
        dif = np.diff(self.sqrt_counts, axis=1)[self.mask[:, 1:] & self.mask[:, :-1]]
        self.noise = float(1.4826 * np.median(np.abs(dif - np.median(dif))) / np.sqrt(2.0))

    @property
    def n_px(self) -> int:
        return int(self.observed.size)

    def transmission(
        self, xray_from_hole: np.ndarray, piece: PieceModel, jacobian: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Blurred ``T = exp(-mu L)`` over the ROI's pixels (M,) and, optionally, its pose
        derivatives (M, 6) (``d(tau, omega)``, see :mod:`navigation.recovery.projection`)."""
        length, dlength = piece_lengths(
            self.dirs,
            xray_from_hole,
            piece.nail_radius_mm,
            piece.half_length_mm,
            piece.hole_radius_mm,
            jacobian,
        )
        t = np.exp(-piece.mu_per_mm * length)
        sigma = piece.blur_sigma_px
        if not jacobian:
            image = t.reshape(self.shape)
            if sigma > 0:
                image = cv2.GaussianBlur(image, (0, 0), sigma)
            return image[self.mask], None
        stack = np.empty((t.size, 7))
        stack[:, 0] = t
        stack[:, 1:] = (-piece.mu_per_mm * t)[:, None] * dlength
        stack = stack.reshape(*self.shape, 7)
        if sigma > 0:
            stack = cv2.GaussianBlur(stack, (0, 0), sigma)
        inside = stack[self.mask]
        return inside[:, 0], inside[:, 1:]


@dataclass(frozen=True)
class PieceFit:
    """One fitted piece: ``xray_from_hole`` (4, 4; z the hole axis, x the nail toward proximal),
    cost (sum of squared sqrt-count residuals), chi (residual RMS / noise), pixel count,
    background coefficients and the Gauss-Newton normal matrix of the pose (6, 6) at the fit."""

    xray_from_hole: np.ndarray
    cost: float
    chi: float
    n_px: int
    background: np.ndarray
    iterations: int
    normal_matrix: np.ndarray


def moved(xray_from_hole: np.ndarray, step: np.ndarray) -> np.ndarray:
    """The pose moved by ``step = (tau (mm), omega (rad))`` in ``xray`` axes about its origin."""
    out = xray_from_hole.copy()
    out[:3, :3] = Rotation.from_rotvec(step[3:6]).as_matrix() @ xray_from_hole[:3, :3]
    out[:3, 3] = xray_from_hole[:3, 3] + step[:3]
    return out


def _evaluate(roi: Roi, pose: np.ndarray, beta: np.ndarray, piece: PieceModel, jacobian: bool):
    t, dt = roi.transmission(pose, piece, jacobian=jacobian)
    t = np.maximum(t, 1e-12)
    bg = np.exp(np.clip(roi.basis @ beta, -50.0, 50.0))
    m = np.sqrt(bg * t)
    if not jacobian:
        return m - roi.observed, None
    jac = np.empty((m.size, 6 + beta.size))
    jac[:, :6] = (0.5 * m / t)[:, None] * dt
    jac[:, 6:] = (0.5 * m)[:, None] * roi.basis
    return m - roi.observed, jac


def initial_background(roi: Roi, pose: np.ndarray, piece: PieceModel) -> np.ndarray:
    """Background coefficients: the log of the bright (off-nail) pixels' median, constant."""
    t0, _ = roi.transmission(pose, piece)
    bright = t0 > 0.5
    level = np.median(roi.observed[bright] ** 2) if np.any(bright) else np.median(roi.observed**2)
    beta = np.zeros(roi.basis.shape[1])
    beta[0] = np.log(max(level, 1.0))  # the basis' constant term
    return beta


def fit_piece(
    roi: Roi,
    start: np.ndarray,
    piece: PieceModel,
    background: np.ndarray | None = None,
    max_iterations: int = MAX_ITERATIONS,
) -> PieceFit:
    """Least-squares pose (and background) of the nail piece from ``start`` (4, 4).

    Levenberg-Marquardt with Marquardt's diagonal scaling; a trial step is evaluated without
    its Jacobian, which is computed once the step is accepted.  Stops when an accepted step
    gains less than ``STOP_DECREASE_NOISE_VAR`` noise variances, when no step gains, or after
    ``max_iterations`` evaluations.
    """
    pose = np.asarray(start, dtype=np.float64).copy()
    beta = initial_background(roi, pose, piece) if background is None else background.copy()
    r, jac = _evaluate(roi, pose, beta, piece, True)
    cost = float(r @ r)
    enough = STOP_DECREASE_NOISE_VAR * max(roi.noise, 1e-6) ** 2
    lam = 1e-3
    iterations = 1
    while iterations < max_iterations:
        a = jac.T @ jac
        g = jac.T @ r
        diag = np.diag(np.maximum(np.diag(a), 1e-12))
        decrease = 0.0
        while iterations < max_iterations and lam < 1e12:
            try:
                step = np.linalg.solve(a + lam * diag, -g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            trial_pose = moved(pose, step[:6])
            trial_beta = beta + step[6:]
            r_new, _ = _evaluate(roi, trial_pose, trial_beta, piece, False)
            iterations += 1
            new_cost = float(r_new @ r_new)
            if new_cost < cost:
                decrease = cost - new_cost
                pose, beta, cost = trial_pose, trial_beta, new_cost
                lam = max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        if decrease < enough:
            break
        r, jac = _evaluate(roi, pose, beta, piece, True)
    rms = float(np.sqrt(cost / r.size))
    chi = rms / roi.noise if roi.noise > 0 else np.inf
    normal = jac[:, :6].T @ jac[:, :6]
    return PieceFit(pose, cost, chi, int(r.size), beta, iterations, normal)
