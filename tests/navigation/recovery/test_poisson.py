"""The compiled Poisson terms against their definitions, on seeded random data."""

import numpy as np
import pytest

from navigation.recovery.poisson import poisson_terms


@pytest.fixture
def data():
    rng = np.random.default_rng(3)
    m_px, k, nb = 500, 8, 5
    t = rng.uniform(0.001, 1.0, m_px)
    dt = rng.normal(size=(m_px, k))
    basis = rng.normal(size=(m_px, nb))
    log_bg = np.log(3000.0) + 0.1 * rng.normal(size=m_px)
    gain = 4.0
    counts = gain * rng.poisson(np.exp(log_bg) * t / gain).astype(np.float64)
    positive = counts > 0
    x_log_x = float(np.sum(counts[positive] * np.log(counts[positive])))
    return t, dt, basis, log_bg, counts, gain, x_log_x


def test_terms_match_the_deviance_and_pearson_definitions(data):
    t, dt, basis, log_bg, counts, gain, x_log_x = data
    r, jac, cost = poisson_terms(t, dt, basis, log_bg, counts, gain, x_log_x)
    m = np.exp(log_bg) * t
    with np.errstate(divide="ignore", invalid="ignore"):
        x_log = np.where(counts > 0, counts * np.log(counts / m), 0.0)
    np.testing.assert_allclose(cost, 2.0 * np.sum(x_log - (counts - m)) / gain, rtol=1e-10)
    w = 1.0 / np.sqrt(gain * m)
    np.testing.assert_allclose(r, (m - counts) * w, rtol=1e-12)
    np.testing.assert_allclose(jac[:, :8], (w * np.exp(log_bg))[:, None] * dt, rtol=1e-12)
    np.testing.assert_allclose(jac[:, 8:], (w * m)[:, None] * basis, rtol=1e-12)


def test_value_only_gives_the_same_cost_and_residuals(data):
    t, dt, basis, log_bg, counts, gain, x_log_x = data
    full = poisson_terms(t, dt, basis, log_bg, counts, gain, x_log_x)
    value = poisson_terms(t, None, basis, log_bg, counts, gain, x_log_x)
    assert value[1] is None
    np.testing.assert_array_equal(value[0], full[0])
    assert value[2] == full[2]


def test_the_gradient_of_the_deviance_is_twice_jt_r(data):
    """Fisher scoring's premise: d(deviance)/d(log-background coefficients) = 2 J^T r."""
    t, dt, basis, log_bg, counts, gain, x_log_x = data
    r, jac, _ = poisson_terms(t, dt, basis, log_bg, counts, gain, x_log_x)
    eps, grad = 1e-6, []
    for j in range(basis.shape[1]):
        up = poisson_terms(t, None, basis, log_bg + eps * basis[:, j], counts, gain, x_log_x)[2]
        down = poisson_terms(t, None, basis, log_bg - eps * basis[:, j], counts, gain, x_log_x)[2]
        grad.append((up - down) / (2 * eps))
    np.testing.assert_allclose(grad, 2.0 * jac[:, 8:].T @ r, rtol=1e-5)
