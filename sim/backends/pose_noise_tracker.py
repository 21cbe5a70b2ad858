"""A tracker modelled by its LED-position noise (the Polaris-class profile of ``models.tracker``).

It reports, in the ``tracker`` frame, where a marker's LEDs are, each coordinate with independent
normal noise of ``position_rms_mm / sqrt(3)`` (so the 3-D RMS is the profile's figure), averaged
over ``n_frames`` frames as a static phase would.  Navigation fits the pose from these points.
"""

from __future__ import annotations

import mujoco
import numpy as np

from models.tracker import PoseNoiseTracker
from sim.scene import names
from sim.units import mm_from_m


class PoseNoiseTrackerSim:
    """LED positions of the scene's markers as a pose-noise tracker measures them."""

    def __init__(
        self,
        model: mujoco.MjModel,
        profile: PoseNoiseTracker,
        world_from_tracker: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        self.model = model
        self.profile = profile
        self.tracker_from_world = np.linalg.inv(world_from_tracker)
        self.rng = rng
        self._ids: dict[str, list[int]] = {}

    def true_leds_mm(self, data: mujoco.MjData, owner: str) -> np.ndarray:
        """(n, 3) the true LED centres of ``owner``'s marker in the tracker frame, mm."""
        ids = self._ids.get(owner) or self._led_ids(owner)
        world = mm_from_m(data.geom_xpos[ids])
        return world @ self.tracker_from_world[:3, :3].T + self.tracker_from_world[:3, 3]

    def _led_ids(self, owner: str) -> list[int]:
        ids = []
        i = 0
        while True:
            gid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, names.led_geom(owner, i))
            if gid < 0:
                break
            ids.append(gid)
            i += 1
        if not ids:
            raise KeyError(f"no marker on {owner!r} in the scene")
        self._ids[owner] = ids
        return ids

    def measure_leds_mm(self, data: mujoco.MjData, owner: str, n_frames: int = 1) -> np.ndarray:
        """(n, 3) measured LED centres, the mean of ``n_frames`` noisy frames, mm."""
        truth = self.true_leds_mm(data, owner)
        sigma = self.profile.position_rms_mm / np.sqrt(3.0)
        noise = self.rng.normal(0.0, sigma, size=(n_frames, *truth.shape)).mean(axis=0)
        return truth + noise
