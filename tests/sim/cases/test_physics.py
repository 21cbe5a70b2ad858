"""The physics-mismatch draws: within the issue's ranges, the blur as drawn, the geometry as
without them."""

from __future__ import annotations

import numpy as np
import pytest

from models.scenario import load_scenario, parts
from sim.cases import physics
from sim.cases.draws import case_scenario, no_distortion
from sim.cases.two_shot import make_two_shot_cases
from sim.xray.intensifier import core_sigma_px


def test_every_draw_lies_in_its_range_and_both_switches_occur():
    rng = np.random.default_rng(3)
    draws = [physics.draw_physics(rng) for _ in range(200)]
    for name, (lo, hi) in {
        "kvp": physics.KVP,
        "spr_no_grid": physics.SPR_NO_GRID,
        "glare_fraction": physics.GLARE,
        "core_blur_px": physics.CORE_BLUR_PX,
        "dose_fraction": physics.DOSE_FRACTION,
    }.items():
        values = np.array([getattr(d, name) for d in draws])
        assert lo <= values.min() and values.max() <= hi, name
        assert values.max() - values.min() > 0.8 * (hi - lo), name  # the range is covered
    assert 50 < sum(d.grid for d in draws) < 150
    assert 50 < sum(d.edge_enhancement for d in draws) < 150


def test_the_exposure_has_the_drawn_blur_dose_and_spectrum():
    base = load_scenario()
    carm = parts(base).carm
    drawn = physics.DrawnPhysics(75.0, 0.6, False, 0.1, 1.3, False, 0.4)
    exposure = physics.exposure_with(base.xray, carm, drawn)
    assert exposure.physics == "realistic"
    assert core_sigma_px(exposure.intensifier, carm.pixel_pitch_mm) == pytest.approx(1.3)
    assert exposure.photons_per_pixel == pytest.approx(0.4 * base.xray.photons_per_pixel)
    assert exposure.source.kvp == 75.0 and exposure.video.edge_gain == 0.0
    assert exposure.scatter.spr_no_grid == 0.6 and not exposure.scatter.grid


def test_drawing_the_physics_leaves_the_case_geometry_as_it_was():
    base = load_scenario()
    plain = case_scenario(base, np.random.default_rng(9), 10.0)
    drawn = case_scenario(base, np.random.default_rng(9), 10.0, physics=True)
    assert plain.nail == drawn.nail and plain.carm == drawn.carm
    assert plain.xray.physics == "ideal" and drawn.xray.physics == "realistic"


def test_a_pair_s_two_shots_share_its_drawn_physics_and_keep_its_geometry():
    base = load_scenario()
    [pair] = make_two_shot_cases(1, seed=4, base=base, physics=True)
    plain = case_scenario(no_distortion(base), np.random.default_rng(4), 10.0)
    assert pair.first.exposure.physics == "realistic"
    assert pair.first.deformation == plain.nail.deformation
    assert pair.first.angular_deg == plain.carm.angular_deg
    # both shots through the realistic chain, whose video is 8 bits (the ideal detector's
    # counts are in the tens of thousands)
    assert 0 < pair.first.image.max() <= 255 and 0 < pair.image2.max() <= 255
