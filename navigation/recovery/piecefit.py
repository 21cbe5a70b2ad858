"""Intensity fit of one nail piece around a hole: the region of interest and a Levenberg-Marquardt
solver over the piece's 6-DOF pose and a smooth background.

In the region of interest (ROI) around a hole the expected counts of pixel ``(u, v)`` are

    m(u, v) = exp(P(u, v)) * (a + (1 - a) G_sigma * exp(-A(L(u, v; pose)) - E))

with ``L`` the ray's length through the nail piece minus its hole
(:func:`navigation.recovery.projection.piece_transmission`), ``A(L) = mu L / (1 + h_mu L)``
the nail's term (its attenuation at the rim less the marrow's it displaces, and its hardening,
both fitted), ``a`` the additive level of scatter and glare under the region (a fraction of
the local level, fitted), ``E`` the canal's term (``EXTRA_NAMES``: the reamed
canal's contrast and radius), ``P`` a smooth background of log-counts (cubic B-splines along the
nail times a polynomial across it) and ``G_sigma`` a Gaussian blur (px; calibration's measure
starts it, the fit frees it).  The cost is the Poisson deviance of the grey levels.  The
Jacobian is exact but for the blur's column (a central difference of two blurs): the blur is
linear, so the pose columns are the blurred ``dT/dpose`` (``T = exp(-A(L) - E)``), and the
background columns are ``m`` times the basis.

The solver is Levenberg-Marquardt on the normal equations (some 35 unknowns, some 10^4
pixels; Nielsen's damping update), with the pose updated on the manifold: ``R <- exp(omega) R``,
``p <- p + tau`` (``xray`` axes, rotation about the hole centre).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.interpolate import BSpline
from scipy.spatial.transform import Rotation

from models.recovery_settings import PieceFitSettings
from navigation.recovery.poisson import poisson_terms
from navigation.recovery.projection import piece_transmission
from navigation.recovery.result import RecoveryRefused

__all__ = [
    "EXTRA_NAMES",
    "FitState",
    "PieceFit",
    "PieceModel",
    "Roi",
    "evaluate",
    "extra_bounds",
    "fit_piece",
    "initial_background",
    "initial_extras",
    "moved",
    "prior_terms",
    "start_cost",
]

# the canal (the reamed medullary canal around the nail, whose filling differs from the cortex
# beyond it): its edge lies half a millimetre outside the nail's and, left to the smooth
# background, biased the nail's apparent width and so the depth (1.3 mm at the hole at 45 mm).
# Then what a real shot leaves unknown (issue 15): the nail's attenuation at its rim and its
# hardening (a spectrum's slope falls as the metal path grows), and the additive level under
# the region (scatter and veiling glare: a fraction of the local level that the nail does not
# darken).  Told the twin's one-energy attenuation instead, the fit was 1.8 deg off on a 70 kVp
# shot and 1.1 deg with 2 % of scatter (issue 15's table).  (A free piecewise-linear transfer
# curve of the metal path, tried instead, needed three times the iterations from a flat start
# and measured worse on the realistic twin: 0.67 against 0.37 deg over 10 shots.)
# Last, the blur itself (px of the full-resolution shot): the calibration's measure starts it,
# the shot decides it, since a real chain's spread is no Gaussian (glare, the video chain's
# edge enhancement) and a C-arm's focus and intensifier drift from what the plate saw.
EXTRA_NAMES = ("k_c", "r_c", "mu", "h_mu", "a", "s_b")  # 1/mm, mm, 1/mm, 1/mm, fraction, px
_AFTER_BLUR = ("a", "s_b")  # the extras applied to the blurred transmission, not per ray
_BLUR_STEP_PX = 0.02  # the central difference of the blur's derivative
NOISE_LAG_PX = 4  # px between the pixels whose differences give the noise


def extra_names() -> tuple[str, ...]:
    """Names of the fitted extras, in order."""
    return EXTRA_NAMES


def extra_bounds(piece: PieceModel) -> dict[str, tuple[float, float]]:
    """Bounds of the extras: the canal's contrast within +-0.2/mm, its radius 0-3 mm beyond the
    nail's; the metal's attenuation 0.05-3/mm (aluminium at 100 keV to steel at 50 keV), its
    hardening up to 0.5/mm (a slope halved over 2 mm), the additive level below 90 % of the
    local one (slightly negative floors let noise pass through zero without a bound's kink)."""
    r = piece.nail_radius_mm
    return {
        "k_c": (-0.2, 0.2),
        "r_c": (r, r + 3.0),
        "mu": (0.05, 3.0),
        "h_mu": (-0.02, 0.5),
        "a": (-0.05, 0.9),
        "s_b": (0.3, 3.0),
    }


def extra_priors(piece: PieceModel) -> dict[str, tuple[float, float]]:
    """Gaussian priors (mean, sd) on the extras the image may leave free: the canal's radius
    0.5 +- 0.5 mm beyond the nail's (the canal is reamed about 1 mm over the nail's diameter,
    12-12.5 mm for the 11 mm nail, docs/models.md §3; the prior is wider), free where the
    canal's contrast is nil (in cancellous bone)."""
    return {"r_c": (piece.nail_radius_mm + 0.5, 0.5)}


def prior_terms(extras: np.ndarray, piece: PieceModel) -> tuple[np.ndarray, np.ndarray]:
    """The priors' residuals (k,) (in standard deviations, added to the cost squared) and their
    derivatives (k, n_extras) in the extras."""
    priors = extra_priors(piece)
    rows = [(j, *priors[name]) for j, name in enumerate(extra_names()) if name in priors]
    residuals = np.array([(extras[j] - mean) / sd for j, mean, sd in rows])
    jacobian = np.zeros((len(rows), extras.size))
    for i, (j, _, sd) in enumerate(rows):
        jacobian[i, j] = 1.0 / sd
    return residuals, jacobian


def initial_extras(piece: PieceModel) -> np.ndarray:
    """Starting extras: a small negative contrast (the filling lighter), the canal 0.5 mm wider
    than the nail, the piece's starting attenuation (measured on the shot), no hardening and no
    additive level, the calibrated blur."""
    start = [-0.02, piece.nail_radius_mm + 0.5, piece.mu_per_mm, 0.0, 0.0]
    return np.array([*start, piece.blur_sigma_px])


@dataclass(frozen=True)
class PieceModel:
    """The modelled nail piece: radii and half-length (mm), the attenuation the fit starts from
    (1/mm; the fit frees it), the blur it starts from (px of the full-resolution shot, as
    calibration measured it; the fit frees it too)."""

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
    settings : PieceFitSettings
        The box's padding and the background's knots and degree.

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
        settings: PieceFitSettings | None = None,
        bin_px: int = 1,
    ) -> None:
        fit = settings or PieceFitSettings()
        self.bin_px = int(bin_px)  # full-resolution pixels per pixel of ``values``, each way
        h, w = values.shape
        across = np.array([-along_px[1], along_px[0]])
        corners = np.array(
            [
                centre_px + a * half_along_px * along_px + b * half_across_px * across
                for a in (-1, 1)
                for b in (-1, 1)
            ]
        )
        u0, v0 = np.floor(corners.min(0)).astype(int) - fit.roi_pad_px
        u1, v1 = np.ceil(corners.max(0)).astype(int) + fit.roi_pad_px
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
        self.basis, self.unit = _background_basis(
            rel[self.mask] @ along_px,
            rel[self.mask] @ across,
            half_along_px,
            half_across_px,
            fit.background_knots,
            fit.background_degree,
        )
        counts = values[v0 : v1 + 1, u0 : u1 + 1].astype(np.float64)
        self.counts = np.maximum(counts[self.mask], 0.0)  # grey levels
        self.sqrt_counts = np.sqrt(np.maximum(counts, 0.0))
        self.observed = self.sqrt_counts[self.mask]
        # the noise of sqrt(grey) (sqrt(gain) / 2 for Poisson quanta times the gain), from
        # differences of pixels NOISE_LAG_PX apart where both are bright (the Gaussian regime):
        # far enough apart that an image chain's light spread and edge enhancement, which
        # correlate neighbours, do not hide part of each pixel's noise
        lag = NOISE_LAG_PX
        pair = self.mask[:, lag:] & self.mask[:, :-lag]
        level = 0.5 * np.percentile(self.observed, 95)
        bright = pair & (self.sqrt_counts[:, lag:] > level) & (self.sqrt_counts[:, :-lag] > level)
        if np.count_nonzero(bright) < 50:
            bright = pair
        dif = (self.sqrt_counts[:, lag:] - self.sqrt_counts[:, :-lag])[bright]
        spread = float(1.4826 * np.median(np.abs(dif - np.median(dif))) / np.sqrt(2.0))
        # at least a grey level's rounding (variance 1/12) in sqrt(grey) at the region's level:
        # on a shot without quantum noise the differences are mostly 0 and so is their spread
        rounding = np.sqrt(1.0 / 12.0) / (2.0 * np.sqrt(max(float(np.median(self.counts)), 1.0)))
        self.noise = max(spread, float(rounding))
        self.gain = 4.0 * self.noise**2  # grey levels per detected quantum
        self.offset: float | np.ndarray = 0.0  # a known log-background added to the basis
        positive = self.counts > 0
        self._x_log_x = float(np.sum(self.counts[positive] * np.log(self.counts[positive])))

    @property
    def n_px(self) -> int:
        return int(self.observed.size)

    def transmission(
        self,
        xray_from_hole: np.ndarray,
        piece: PieceModel,
        extras: np.ndarray | None = None,
        jacobian: bool = False,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Blurred transmission over the ROI's pixels (M,) and, optionally, its derivatives
        (M, 6 + n_extras): pose (``d(tau, omega)``, see :mod:`navigation.recovery.projection`)
        then the extras (:func:`extra_names`).

        ``T = exp(-mu L_material - k_c L_canal)`` with the canal of radius ``r_c``; ``k_c`` is
        the canal filling's attenuation less the bone's beyond it, 1/mm.
        """
        names = extra_names()
        extras = initial_extras(piece) if extras is None else extras
        value = dict(zip(names, extras, strict=True))
        sizes = (
            piece.nail_radius_mm,
            piece.half_length_mm,
            piece.hole_radius_mm,
            value.get("r_c", 0.0),
            value.get("h_t", 0.0),
        )
        coefficients = (
            value.get("mu", piece.mu_per_mm),
            value.get("k_h", 0.0),
            value.get("k_c", 0.0),
            value.get("k_t", 0.0),
            value.get("h_mu", 0.0),
        )
        per_ray = tuple(name for name in names if name not in _AFTER_BLUR)
        t, dt = piece_transmission(
            self.dirs, xray_from_hole, sizes, coefficients, per_ray, jacobian
        )
        sigma = self.blur_here_px(value.get("s_b", piece.blur_sigma_px))
        blurred = self._blur(t, sigma)  # a blur of 0 px is the identity (see _blur)
        derivs = None
        if dt is not None:  # the derivatives need no float64 precision: blurred in float32
            stack = self._blur(dt.reshape(*self.shape, dt.shape[1]), sigma)
            derivs = stack.astype(np.float64)
        value_out, derivs = _with_level(blurred, derivs, value.get("a", 0.0))
        if derivs is None or "s_b" not in names:
            return value_out, derivs
        s_b, h = value["s_b"], _BLUR_STEP_PX
        wider = self._blur(t, self.blur_here_px(s_b + h), self._ksize(sigma + h))
        narrower = self._blur(t, self.blur_here_px(s_b - h), self._ksize(sigma + h))
        d_blur = (1.0 - value.get("a", 0.0)) * (wider - narrower) / (2.0 * h)
        return value_out, np.column_stack([derivs, d_blur])

    def blur_here_px(self, sigma_full_px: float) -> float:
        """The blur (px of this ROI's grid) of a full-resolution blur: a binned pixel adds its
        own spread ((b^2 - 1) / 12 px^2) and counts ``b`` pixels a step."""
        b = self.bin_px
        if b == 1:
            return float(sigma_full_px)
        return float(np.sqrt(max(sigma_full_px, 0.0) ** 2 + (b * b - 1) / 12) / b)

    @staticmethod
    def _ksize(sigma: float) -> int:
        return 2 * int(np.ceil(4.0 * sigma)) + 1

    def _blur(self, t: np.ndarray, sigma: float, ksize: int | None = None) -> np.ndarray:
        """The ROI's pixels of ``t`` (N,) or (N, k) blurred by ``sigma`` (px here); below
        1e-3 px the 3-tap kernel's side weights are exactly 0, so no blur is the identity."""
        k = ksize or self._ksize(sigma)
        image = t.reshape(self.shape) if t.ndim == 1 else t
        return cv2.GaussianBlur(image, (k, k), max(sigma, 1e-3))[self.mask]


def _with_level(blurred: np.ndarray, derivs: np.ndarray | None, level: float):
    """``a + (1 - a) T`` (the additive level ``a``, a fraction of the local background; a
    constant passes the blur unchanged) and its derivatives: the others scaled by ``1 - a``,
    then ``d/da = 1 - T`` as the last column."""
    value = level + (1.0 - level) * blurred
    if derivs is None:
        return value, None
    return value, np.column_stack([(1.0 - level) * derivs, 1.0 - blurred])


def _background_basis(s, c, half_s, half_c, n_intervals: int, degree: int):
    """(M, n) basis of the log-background at along/across offsets (px) and the coefficients
    ``unit`` (n,) of the constant 1: cubic B-splines along the nail (``n_intervals`` over the
    ROI) times a polynomial of ``degree`` across it.  A quadratic over the whole ROI could not
    follow the bone's own edges along the nail (the metaphysis' cancellous front, the cortex
    thinning) and biased the hole behind them by 0.3 deg."""
    k = 3
    inner = np.linspace(-half_s - 1, half_s + 1, n_intervals + 1)
    h = inner[1] - inner[0]
    knots = np.r_[inner[0] - h * np.arange(k, 0, -1), inner, inner[-1] + h * np.arange(1, k + 1)]
    along = BSpline.design_matrix(s, knots, k).toarray()
    along = along[:, along.max(0) > 1e-3]
    vn = c / half_c
    across = np.stack([vn**j for j in range(degree + 1)], axis=1)
    basis = (along[:, :, None] * across[:, None, :]).reshape(len(s), -1)
    unit = np.zeros(basis.shape[1])
    unit[:: across.shape[1]] = 1.0  # the splines sum to 1 (partition of unity)
    return np.ascontiguousarray(basis), unit


@dataclass(frozen=True)
class PieceFit:
    """One fitted piece: ``xray_from_hole`` (4, 4; z the hole axis, x the nail toward proximal),
    cost (Poisson deviance with the priors, noise variances), chi (Pearson residual RMS),
    pixel count, background coefficients, and the pose's covariance (6, 6; ``tau`` mm then
    ``omega`` rad, ``xray`` axes) at the fit: the pose block of the inverse of the whole
    Gauss-Newton normal matrix (the extras and the background marginalised), scaled by
    ``chi^2`` where the residuals exceed the noise.  It assumes independent pixels; a chain's
    light spread correlates neighbours, so it is a lower bound of the fit's spread."""

    xray_from_hole: np.ndarray
    cost: float
    chi: float
    n_px: int
    background: np.ndarray
    iterations: int
    pose_covariance: np.ndarray
    extras: np.ndarray = field(default_factory=lambda: np.zeros(0))


def moved(xray_from_hole: np.ndarray, step: np.ndarray) -> np.ndarray:
    """The pose moved by ``step = (tau (mm), omega (rad))`` in ``xray`` axes about its origin."""
    out = xray_from_hole.copy()
    out[:3, :3] = Rotation.from_rotvec(step[3:6]).as_matrix() @ xray_from_hole[:3, :3]
    out[:3, 3] = xray_from_hole[:3, 3] + step[:3]
    return out


def evaluate(roi: Roi, state: FitState, piece: PieceModel, jacobian: bool):
    """(weighted residuals (M,), their Jacobian (M, n) or None, cost in noise variances).

    The cost is the Poisson deviance of the grey levels over the gain,
    ``2 sum(x log(x / m) - (x - m)) / g``; the residuals ``(m - x) / sqrt(g m)`` and their
    Jacobian (weights frozen) give the Fisher-scoring step.  (Least squares on square-root
    counts, the first version's choice, is biased in the nearly black nail.)
    """
    t, dt = roi.transmission(state.pose, piece, state.extras, jacobian=jacobian)
    log_bg = roi.basis @ state.beta + roi.offset
    return poisson_terms(t, dt, roi.basis, log_bg, roi.counts, roi.gain, roi._x_log_x)


@dataclass(frozen=True)
class FitState:
    """The fitted unknowns: pose (4, 4), extras (:data:`EXTRA_NAMES`) and background
    coefficients."""

    pose: np.ndarray
    extras: np.ndarray
    beta: np.ndarray

    def stepped(self, step: np.ndarray, bounds: list[tuple[float, float]]) -> FitState:
        n = 6 + self.extras.size
        extras = self.extras + step[6:n]
        for j, (lo, hi) in enumerate(bounds):
            extras[j] = min(max(extras[j], lo), hi)
        return FitState(moved(self.pose, step[:6]), extras, self.beta + step[n:])


def initial_background(roi: Roi, pose: np.ndarray, piece: PieceModel) -> np.ndarray:
    """Background coefficients: the log of the bright (off-nail) pixels' median, constant."""
    t0, _ = roi.transmission(pose, piece)
    bright = t0 > 0.5
    level = np.median(roi.observed[bright] ** 2) if np.any(bright) else np.median(roi.observed**2)
    return np.log(max(level, 1.0)) * roi.unit  # basis @ unit = 1


def start_cost(roi: Roi, pose: np.ndarray, piece: PieceModel) -> float:
    """The cost (noise variances) of ``pose`` (4, 4) with the starting background and extras:
    a cheap score to compare starts by."""
    state = FitState(pose, initial_extras(piece), initial_background(roi, pose, piece))
    return evaluate(roi, state, piece, False)[2]


def fit_piece(
    roi: Roi,
    start: np.ndarray,
    piece: PieceModel,
    background: np.ndarray | None = None,
    extras: np.ndarray | None = None,
    settings: PieceFitSettings | None = None,
    stop_decrease: float | None = None,
) -> PieceFit:
    """The nail piece's pose, background and extras that minimise the cost (the Poisson
    deviance plus the extras' priors, :func:`extra_priors`) from ``start`` (4, 4).

    ``background`` and ``extras`` start the background coefficients and the extras (default:
    :func:`initial_background`, :func:`initial_extras`).

    Levenberg-Marquardt (Fisher scoring) with Marquardt's diagonal scaling; a trial step is
    evaluated without its Jacobian, which is computed once the step is accepted.  Stops when an
    accepted step gains less than ``stop_decrease`` noise variances (default: the settings'
    ``stop_decrease_noise_var``), when no step gains, or after ``settings.max_iterations``
    evaluations.
    """
    fit = settings or PieceFitSettings()
    max_iterations = fit.max_iterations
    stop_decrease = fit.stop_decrease_noise_var if stop_decrease is None else stop_decrease
    pose = np.asarray(start, dtype=np.float64).copy()
    beta = initial_background(roi, pose, piece) if background is None else background.copy()
    extras = initial_extras(piece) if extras is None else np.array(extras, dtype=np.float64)
    state = FitState(pose, extras, beta)
    limits = extra_bounds(piece)
    bounds = [limits[name] for name in extra_names()]

    extra_cols = slice(6, 6 + state.extras.size)

    def with_priors(state: FitState, jacobian: bool):
        """The pixels' residuals and Jacobian, the normal equations (priors added) and the
        cost."""
        r, jac, cost = evaluate(roi, state, piece, jacobian)
        prior, prior_jac = prior_terms(state.extras, piece)
        cost += float(prior @ prior)
        if not jacobian:
            return r, None, None, cost
        a, g = jac.T @ jac, jac.T @ r  # the Gauss-Newton normal equations
        a[extra_cols, extra_cols] += prior_jac.T @ prior_jac
        g[extra_cols] += prior_jac.T @ prior
        return r, jac, (a, g), cost

    r, _, (a, g), cost = with_priors(state, True)
    enough = stop_decrease
    lam, growth = 1e-3, 2.0
    iterations = 1
    while iterations < max_iterations:
        diag = np.diag(np.maximum(np.diag(a), 1e-12))
        decrease = 0.0
        while iterations < max_iterations and lam < 1e12:
            try:
                step = np.linalg.solve(a + lam * diag, -g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            predicted = -(2.0 * g @ step + step @ a @ step)  # the Gauss-Newton model's gain
            if predicted < 0.5 * enough:
                break  # converged: no step can gain enough
            trial = state.stepped(step, bounds)
            new_cost = with_priors(trial, False)[3]
            iterations += 1
            if new_cost < cost:
                decrease = cost - new_cost
                state, cost = trial, new_cost
                # Nielsen's damping update: shrink as far as the model predicted the gain
                rho = decrease / predicted
                lam = max(lam * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), fit.lambda_min)
                growth = 2.0
                break
            lam *= growth
            growth *= 2.0
        if decrease < enough:
            break
        r, _, (a, g), cost = with_priors(state, True)
    chi = float(np.sqrt(np.mean(r**2)))  # Pearson residual RMS: 1 if it fits
    covariance = _pose_covariance(a) * max(chi, 1.0) ** 2
    return PieceFit(
        state.pose, cost, chi, int(r.size), state.beta, iterations, covariance, state.extras
    )


def _pose_covariance(normal: np.ndarray) -> np.ndarray:
    """The pose block (6, 6) of ``normal``'s inverse (infinite where it is singular)."""
    try:
        return np.linalg.inv(normal)[:6, :6]
    except np.linalg.LinAlgError:
        return np.full((6, 6), np.inf)
