"""The Bumblebee-class rig in the loop: rendered IR image pairs of the twin, tracked by
``navigation.tracking`` exactly as a real rig's would be.

``RenderedStereoCamera`` is the twin's rig as a ``hardware.interface.StereoCamera``;
``SimStereoTracker`` wraps it in ``navigation.tracking.CameraTracker`` as a run's ``Tracker``.
The rig geometry given to tracking is the camera model's (``StereoRig.from_camera``); the stereo
calibration's own error is measured separately (docs/results.md, tracking).
"""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np

from hardware.interface import Clock, StereoFrame, TrackerFrame
from models.markers import LedMarker
from models.tracker import StereoCamera
from navigation.tracking import CameraTracker, StereoRig
from sim.ir.render import IrStereoRenderer

TRACKED = ("bone", "robot", "carm")
MAX_RMS_MM = 2.0  # the rendered rig's LED triangulation scatter (docs/results.md, tracking)
TOLERANCE_MM = 3.5


class RenderedStereoCamera:
    """Rendered frames of ``data`` from the scene's tracker cameras, stamped by ``clock``."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator, clock: Clock
    ) -> None:
        self.renderer = IrStereoRenderer(SimpleNamespace(model=model))
        self.data, self.rng, self.clock = data, rng, clock

    def grab(self) -> StereoFrame:
        now = self.clock.now_s()
        frame = self.renderer.render(self.data, self.rng, timestamp_s=now)
        return StereoFrame(frame.left, frame.right, now, now)

    def close(self) -> None:
        self.renderer.close()


def rendered_tracker(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: StereoCamera,
    markers: dict[str, LedMarker],
    rng: np.random.Generator,
    clock: Clock,
) -> CameraTracker:
    """``CameraTracker`` over the twin's rendered rig, for ``markers``."""
    return CameraTracker(
        RenderedStereoCamera(model, data, rng, clock),
        StereoRig.from_camera(camera),
        markers,
        max_rms_mm=MAX_RMS_MM,
        tolerance_mm=TOLERANCE_MM,
    )


class SimStereoTracker:
    """A run's tracker: marker poses from rendered frames; ``hidden`` markers are reported
    missing (covered)."""

    def __init__(
        self,
        scene,
        data: mujoco.MjData,
        camera: StereoCamera,
        markers: dict[str, LedMarker],
        rng: np.random.Generator,
        clock: Clock,
        *,
        tracked: tuple[str, ...] = TRACKED,
    ) -> None:
        subset = {name: markers[name] for name in tracked}
        self.tracker = rendered_tracker(scene.model, data, camera, subset, rng, clock)
        self.period_s = 1.0 / camera.frame_rate_hz
        self.hidden: set[str] = set()

    def poll(self) -> TrackerFrame:
        frame = self.tracker.poll()
        poses = {k: v for k, v in frame.poses.items() if k not in self.hidden}
        missing = dict(frame.missing) | {
            k: "marker not visible to the tracker" for k in self.hidden
        }
        return TrackerFrame(frame.timestamp_s, poses, missing)
