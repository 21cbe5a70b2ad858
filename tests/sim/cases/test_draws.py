"""What a case draws: Krettek's deformations."""

from __future__ import annotations

import numpy as np
import pytest

from sim.cases import KRETTEK, draw_deformation


def test_deformations_follow_krettek_on_average():
    rng = np.random.default_rng(0)
    draws = [draw_deformation(rng) for _ in range(2000)]
    assert abs(np.mean([d.dorsal_mm for d in draws]) + 7.8) < 0.4  # 3 standard errors
    assert abs(np.std([d.lateral_mm for d in draws]) - 3.5) < 0.2


def test_a_range_in_sd_spans_krettek_s_mean_plus_minus_that_many_sd_uniformly():
    rng = np.random.default_rng(1)
    draws = [draw_deformation(rng, range_sd=3.0) for _ in range(2000)]
    for key, (mean, sd) in KRETTEK.items():
        values = np.array([getattr(d, key) for d in draws])
        assert values.min() >= mean - 3 * sd and values.max() <= mean + 3 * sd
        assert values.min() < mean - 2.9 * sd and values.max() > mean + 2.9 * sd  # edges reached
        assert abs(np.std(values) - 6 * sd / np.sqrt(12)) < 0.05 * 6 * sd / np.sqrt(12)


def test_a_range_of_no_sd_is_refused():
    with pytest.raises(ValueError, match="range_sd"):
        draw_deformation(np.random.default_rng(0), range_sd=0.0)
