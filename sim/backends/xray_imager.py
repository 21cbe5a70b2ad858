"""The twin's C-arm as an ``hardware.interface.XrayImager``: renders a shot of the scene's state.

Each shot reports what a C-arm's DICOM header says of it (``hardware.dicom_shot``'s keys): the
geometry of the C-arm model, the positioner's angles from the beam's direction at the exposure
(DICOM's patient-based angles, PS3.3 C.8.7.5: primary in the transverse plane, +90 toward the
patient's left; secondary in the sagittal plane, +90 cranial; both of the direction from the
isocentre to the detector, the ``world`` frame being +x cranial, +y left, +z anterior), the
tube's kVp where the physics has a spectrum, and the twin's photons per pixel.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hardware.interface import Clock, XrayShot
from models.carm import XrayExposure
from sim.scene import Scene
from sim.xray.render import shared_renderer, world_from_xray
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
            image=image, timestamp_s=self.clock.now_s(), exposure=self.technique(), source="sim"
        )

    def technique(self) -> dict[str, float]:
        """The exposure keys of a shot taken now (units in the names; angles in degrees as the
        DICOM header has them)."""
        carm = self.scene.parts.carm
        beam = world_from_xray(self.scene.model, self.data)[:3, 2]  # toward the detector
        out = {
            "photons_per_pixel": float(self.exposure.photons_per_pixel),
            "sid_mm": float(carm.source_to_image_mm),
            "sod_mm": float(carm.source_to_isocentre_mm),
            "pixel_spacing_mm": float(carm.pixel_pitch_mm),
            "primary_angle_deg": float(np.degrees(np.arctan2(beam[1], beam[2]))),
            "secondary_angle_deg": float(np.degrees(np.arcsin(np.clip(beam[0], -1.0, 1.0)))),
        }
        if self.exposure.physics == "realistic":
            out["kvp"] = float(self.exposure.source.kvp)
        return out

    def _shoot(self, rng: np.random.Generator) -> np.ndarray:
        return take_shot(self.scene, self.data, self.exposure, rng, renderer=self.renderer)
