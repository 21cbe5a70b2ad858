"""One shot of a scene's state: line integrals through the scene, then the detector.

Every shot the twin takes (the imager backend, the calibration plate's shots, the recovery
cases, the tool-curve database, the benchmark) goes through :func:`take_shot`, so the chain
scene -> renderer -> line integrals -> ``expose`` is written once.  The renderer comes from the
bounded per-process cache :func:`sim.xray.render.shared_renderer` (one per C-arm model and
distortion switch: preparing its rays costs seconds).
"""

from __future__ import annotations

import mujoco
import numpy as np

from models.carm import XrayExposure
from sim.scene import Scene
from sim.xray.detector import expose
from sim.xray.render import XrayRenderer, shared_renderer


def take_shot(
    scene: Scene,
    data: mujoco.MjData,
    exposure: XrayExposure,
    rng: np.random.Generator,
    extra_integrals: np.ndarray | None = None,
    *,
    renderer: XrayRenderer | None = None,
) -> np.ndarray:
    """(H, W) uint16 image of ``data``'s current state (kinematics must be current).

    ``extra_integrals`` (H, W) are added to the scene's line integrals before the detector (an
    object the scene does not hold, e.g. an occluding steel rod); ``renderer`` replaces the
    shared one of ``scene.parts.carm`` and ``exposure.distortion`` (a test's own renderer).
    The detector's noise is drawn from ``rng``.
    """
    carm = scene.parts.carm
    renderer = renderer or shared_renderer(carm, exposure.distortion)
    integrals = renderer.line_integrals(scene.model, data)
    if extra_integrals is not None:
        integrals = integrals + extra_integrals.astype(integrals.dtype)
    return expose(integrals, carm, exposure, rng)
