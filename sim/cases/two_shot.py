"""Two-shot cases: one scene shot from two C-arm poses, the relative pose exact (sim only)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from models.scenario import Scenario
from navigation.geometry import Axis, invert
from sim.cases.draws import case_scenario, no_distortion
from sim.cases.recovery import RecoveryCase
from sim.cases.truth import true_axes_xray
from sim.scene import build_scene
from sim.xray.render import world_from_xray
from sim.xray.shot import take_shot


@dataclass(frozen=True)
class TwoShotCase:
    """Two shots of one scene from two C-arm poses, the second's pose from the first and the
    truth in the first shot's ``xray`` frame (sim only)."""

    first: RecoveryCase
    image2: np.ndarray
    xray2_from_xray1: np.ndarray

    @property
    def truth_xray(self) -> dict[str, Axis]:
        """The holes' true axes in the first shot's ``xray`` frame, mm."""
        return self.first.truth_xray


def make_two_shot_cases(
    n: int,
    seed: int = 0,
    carm_range_deg: float = 10.0,
    second_angular_deg: float = 15.0,
    base: Scenario | None = None,
    physics: bool = False,
) -> list[TwoShotCase]:
    """``n`` seeded pairs: the first shot as :func:`~sim.cases.recovery.make_cases`, the second
    with the C-arm's angular rotation ``second_angular_deg`` away from the first, across true
    lateral (so both stay within +-15 deg of it, where the hole detector works); the relative
    pose is exact (the tracker's error is not added).  ``physics``: each pair's realistic
    exposure drawn (:mod:`sim.cases.physics`), the same for both shots (one C-arm)."""
    base = no_distortion(base)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        scenario = case_scenario(base, rng, carm_range_deg, physics)
        shots = []
        side = -1.0 if scenario.carm.angular_deg >= 0 else 1.0
        for extra in (0.0, side * second_angular_deg):
            carm = replace(scenario.carm, angular_deg=scenario.carm.angular_deg + extra)
            scene = build_scene(replace(scenario, carm=carm))
            data = scene.make_data()
            image = take_shot(scene, data, scenario.xray, rng)
            shots.append((image, world_from_xray(scene.model, data), scene, data))
        (image1, w_x1, scene1, data1), (image2, w_x2, _, _) = shots
        first = RecoveryCase(
            image1,
            scene1.parts.carm.intrinsics(),
            true_axes_xray(scene1, data1),
            scenario.nail.deformation,
            scenario.carm.angular_deg,
            scenario.carm.orbital_deg,
            scenario.xray,
        )
        out.append(TwoShotCase(first, image2, invert(w_x2) @ w_x1))
    return out
