"""What a case draws: Krettek's deformations."""

from __future__ import annotations

import numpy as np

from sim.cases import draw_deformation


def test_deformations_follow_krettek_on_average():
    rng = np.random.default_rng(0)
    draws = [draw_deformation(rng) for _ in range(2000)]
    assert abs(np.mean([d.dorsal_mm for d in draws]) + 7.8) < 0.4  # 3 standard errors
    assert abs(np.std([d.lateral_mm for d in draws]) - 3.5) < 0.2
