"""The twin's C-arm as an ``hardware.interface.XrayImager``: renders a shot of the scene's state."""

from __future__ import annotations

import mujoco
import numpy as np

from hardware.interface import Clock, XrayShot
from models.carm import XrayExposure
from sim.scene import Scene
from sim.xray.render import shared_renderer
from sim.xray.shot import take_shot


class SimXrayImager:
    """Shots of ``data``'s current state (kinematics must be current) through the scenario's
    image chain; ``n_shots`` counts the exposures taken (the patient's fluoroscopy dose)."""

    def __init__(
        self,
        scene: Scene,
        data: mujoco.MjData,
        exposure: XrayExposure,
        rng: np.random.Generator,
        clock: Clock,
    ) -> None:
        self.scene, self.data, self.exposure = scene, data, exposure
        self.rng, self.clock = rng, clock
        self.renderer = shared_renderer(scene.parts.carm, exposure.distortion)
        self.n_shots = 0

    def warm_up(self) -> None:
        """Run the compiled kernels once (no shot counted, no draw from the run's generator): the
        first call loads them, holding Python's lock for a moment, which must not happen while a
        robot's heartbeat thread has to run."""
        self._shoot(np.random.default_rng(0))

    def acquire(self) -> XrayShot:
        image = self._shoot(self.rng)
        self.n_shots += 1
        return XrayShot(
            image=image,
            timestamp_s=self.clock.now_s(),
            exposure={"photons_per_pixel": float(self.exposure.photons_per_pixel)},
            source="sim",
        )

    def _shoot(self, rng: np.random.Generator) -> np.ndarray:
        return take_shot(self.scene, self.data, self.exposure, rng, renderer=self.renderer)
