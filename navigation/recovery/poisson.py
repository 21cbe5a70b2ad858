"""The Poisson deviance of a ROI's grey levels against the model, its Pearson residuals and
their Jacobian, in one compiled pass (the fit's inner loop; :mod:`navigation.recovery.piecefit`).

For grey levels ``x`` (quanta times the gain ``g``) and expected levels ``m = exp(b) T`` (``b`` the
log-background, ``T`` the blurred transmission):

- deviance over the gain: ``2 / g * sum(x log(x / m) - (x - m))`` (the ``x log x`` term is the
  caller's constant);
- Pearson residuals ``r = (m - x) / sqrt(g m)``;
- Jacobian with the weights frozen (Fisher scoring): ``dr = w dm``, ``dm = exp(b) dT`` for the
  transmission's parameters and ``m`` times the basis for the background's.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["poisson_terms", "warm_up"]

_T_FLOOR = 1e-12
_LOG_BG_LIMIT = 50.0


@numba.njit(cache=True, nogil=True)
def _terms(t, dt, basis, log_bg, x, gain, want_jacobian, r, jac):
    """Fills ``r`` (M,) and, when asked, ``jac`` (M, k + nb); returns ``sum(x log m) - sum(m)``."""
    k = dt.shape[1]
    total = 0.0
    for i in range(t.shape[0]):
        bg = math.exp(min(max(log_bg[i], -_LOG_BG_LIMIT), _LOG_BG_LIMIT))
        ti = max(t[i], _T_FLOOR)
        m = bg * ti
        total += x[i] * math.log(m) - m
        w = 1.0 / math.sqrt(gain * m)
        r[i] = (m - x[i]) * w
        if want_jacobian:
            wb = w * bg
            for j in range(k):
                jac[i, j] = wb * dt[i, j]
            wm = w * m
            for j in range(basis.shape[1]):
                jac[i, k + j] = wm * basis[i, j]
    return total


def poisson_terms(
    t: np.ndarray,
    dt: np.ndarray | None,
    basis: np.ndarray,
    log_background: np.ndarray,
    counts: np.ndarray,
    gain: float,
    x_log_x: float,
) -> tuple[np.ndarray, np.ndarray | None, float]:
    """Pearson residuals (M,), their Jacobian (M, k + nb) when ``dt`` (M, k) is given, and the
    deviance in noise variances.

    ``t`` (M,) the blurred transmission, ``basis`` (M, nb) the log-background's basis and
    ``log_background`` (M,) its value, ``counts`` (M,) the grey levels, ``gain`` grey levels per
    quantum, ``x_log_x`` the constant ``sum(x log x)`` over the positive counts.
    """
    jacobian = dt is not None
    m = t.shape[0]
    r = np.empty(m)
    derivs = np.ascontiguousarray(dt) if jacobian else np.empty((m, 0))
    jac = np.empty((m, derivs.shape[1] + basis.shape[1])) if jacobian else np.empty((1, 1))
    total = _terms(
        np.ascontiguousarray(t),
        derivs,
        np.ascontiguousarray(basis),
        np.ascontiguousarray(log_background),
        np.ascontiguousarray(counts, dtype=np.float64),
        float(gain),
        jacobian,
        r,
        jac,
    )
    cost = 2.0 * (x_log_x - total - float(np.sum(counts))) / gain
    return r, (jac if jacobian else None), cost


def warm_up() -> None:
    """Load the compiled kernel now (its first call holds Python's lock while it loads)."""
    one = np.ones(1)
    poisson_terms(one, np.ones((1, 1)), np.ones((1, 1)), np.zeros(1), one, 1.0, 0.0)
    poisson_terms(one, None, np.ones((1, 1)), np.zeros(1), one, 1.0, 0.0)
