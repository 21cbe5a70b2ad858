"""The Bumblebee-class rig in the loop, as an ``hardware.interface.Tracker``: each frame is a
rendered IR image pair of the twin, tracked by ``navigation.tracking.track_frame``.

The rig's geometry given to tracking is the camera model's (``StereoRig.from_camera``); the
stereo calibration's own error is measured separately (docs/results.md, tracking).  The camera
runs at its frame rate; a frame is stamped with the time its images were taken.
"""

from __future__ import annotations

import numpy as np

from hardware.interface import Clock, TrackerFrame
from models.markers import LedMarker
from models.tracker import StereoCamera
from navigation.tracking import MarkerPose, StereoRig, track_frame
from sim.ir.render import IrStereoRenderer
from sim.scene import Scene

TRACKED = ("bone", "robot", "carm")
MAX_RMS_MM = 2.0  # the rendered rig's LED triangulation scatter (docs/results.md, tracking)
TOLERANCE_MM = 3.5


class SimStereoTracker:
    """Marker poses from rendered stereo frames of ``data`` (mm, ``tracker`` frame)."""

    def __init__(
        self,
        scene: Scene,
        data,
        camera: StereoCamera,
        markers: dict[str, LedMarker],
        rng: np.random.Generator,
        clock: Clock,
        *,
        tracked: tuple[str, ...] = TRACKED,
    ) -> None:
        self.data, self.clock, self.rng = data, clock, rng
        self.renderer = IrStereoRenderer(scene)
        self.rig = StereoRig.from_camera(camera)
        self.markers = {name: markers[name] for name in tracked}
        self.period_s = 1.0 / camera.frame_rate_hz
        self.hidden: set[str] = set()

    def poll(self) -> TrackerFrame:
        now = self.clock.now_s()
        frame = self.renderer.render(self.data, self.rng, timestamp_s=now)
        found = track_frame(
            frame.left,
            frame.right,
            self.rig,
            self.markers,
            timestamp_s=now,
            max_rms_mm=MAX_RMS_MM,
            tolerance_mm=TOLERANCE_MM,
        )
        poses, missing = {}, {}
        for name, result in found.items():
            if name in self.hidden:
                missing[name] = "marker not visible to the tracker"
            elif isinstance(result, MarkerPose):
                poses[name] = result.tracker_from_marker
            else:
                missing[name] = result.reason
        return TrackerFrame(timestamp_s=now, poses=poses, missing=missing)

    def close(self) -> None:
        self.renderer.close()
