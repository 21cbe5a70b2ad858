"""One-shot recovery cases: seeded lateral shots of the twin with each hole's true axis.

A case draws the nail's deformation and the C-arm's rotation (``sim.cases.draws``), renders the
shot with the scenario's dose and image chain, and keeps the true ``hole_<name>`` axes in the
shot's ``xray`` frame for scoring only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.carm import XrayExposure
from models.nail import NailDeformation
from models.scenario import Scenario, load_scenario
from navigation.geometry import Axis
from sim.cases.draws import case_scenario
from sim.cases.truth import true_axes_xray
from sim.scene import build_scene
from sim.xray.shot import take_shot


@dataclass(frozen=True)
class RecoveryCase:
    """One shot and its truth (sim only)."""

    image: np.ndarray
    K: np.ndarray
    truth_xray: dict[str, Axis]
    deformation: NailDeformation
    angular_deg: float
    orbital_deg: float
    exposure: XrayExposure | None = None  # the shot's own (drawn) physics, for its report row


def make_cases(
    n: int,
    seed: int = 0,
    carm_range_deg: float = 10.0,
    base: Scenario | None = None,
    physics: bool = False,
    deformation_range_sd: float | None = None,
) -> list[RecoveryCase]:
    """``n`` seeded lateral shots with their truth; ``physics``: each with a drawn realistic
    exposure (:mod:`sim.cases.physics`); ``deformation_range_sd``: the deformations drawn
    uniformly within Krettek's mean +- that many sd (:func:`~sim.cases.draws.draw_deformation`)."""
    base = base or load_scenario()
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        scenario = case_scenario(base, rng, carm_range_deg, physics, deformation_range_sd)
        scene = build_scene(scenario)
        data = scene.make_data()
        image = take_shot(scene, data, scenario.xray, rng)
        cases.append(
            RecoveryCase(
                image,
                scene.parts.carm.intrinsics(),
                true_axes_xray(scene, data),
                scenario.nail.deformation,
                scenario.carm.angular_deg,
                scenario.carm.orbital_deg,
                scenario.xray,
            )
        )
    return cases
