"""What a case draws: the nail's deformation (Krettek) and the C-arm's rotation off lateral.

The deformation follows the documented distributions (Krettek: lateral -4.5 +- 3.5 mm, dorsal
-7.8 +- 5.8 mm, torsion 0.3 +- 0.7 deg; docs/models.md §2); the C-arm's angular and orbital
rotations are uniform within +-``carm_range_deg`` of true lateral.  With ``range_sd = K`` each
deformation value is drawn uniformly within Krettek's mean +- K standard deviations instead
(K = 3: lateral -15.0 to 6.0 mm, dorsal -25.2 to 9.6 mm, torsion -1.8 to 2.4 deg), so that the
bends at the distribution's edge are sampled as often as the typical ones.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.nail import NailDeformation
from models.scenario import Scenario, load_scenario, parts
from sim.cases.physics import draw_physics, exposure_with

KRETTEK = {"lateral_mm": (-4.5, 3.5), "dorsal_mm": (-7.8, 5.8), "torsion_deg": (0.3, 0.7)}


def draw_deformation(rng: np.random.Generator, range_sd: float | None = None) -> NailDeformation:
    """A deformation drawn from Krettek's means and standard deviations; with ``range_sd``,
    uniformly within mean +- ``range_sd`` standard deviations."""
    if range_sd is None:
        values = {key: rng.normal(mean, sd) for key, (mean, sd) in KRETTEK.items()}
    elif range_sd > 0:
        values = {
            key: rng.uniform(mean - range_sd * sd, mean + range_sd * sd)
            for key, (mean, sd) in KRETTEK.items()
        }
    else:
        raise ValueError(f"range_sd: must be positive, got {range_sd}")
    return NailDeformation(**values)


def case_scenario(
    base: Scenario,
    rng: np.random.Generator,
    carm_range_deg: float,
    physics: bool = False,
    deformation_range_sd: float | None = None,
) -> Scenario:
    """The base scenario with a drawn deformation (``deformation_range_sd``: see
    :func:`draw_deformation`) and C-arm rotation, and with ``physics`` a drawn realistic
    exposure (:mod:`sim.cases.physics`; drawn after the rest, so a seed's geometry is the same
    either way)."""
    angular, orbital = rng.uniform(-carm_range_deg, carm_range_deg, 2)
    deformation = draw_deformation(rng, deformation_range_sd)
    nail = replace(base.nail, deformation=deformation)
    carm = replace(base.carm, angular_deg=float(angular), orbital_deg=float(orbital))
    scenario = replace(base, nail=nail, carm=carm)
    if physics:
        drawn = draw_physics(rng)
        scenario = replace(scenario, xray=exposure_with(base.xray, parts(base).carm, drawn))
    return scenario


def no_distortion(base: Scenario | None) -> Scenario:
    """``base`` (default: the default scenario) without the intensifier's distortion."""
    base = base or load_scenario()
    return replace(base, xray=replace(base.xray, distortion=False))
