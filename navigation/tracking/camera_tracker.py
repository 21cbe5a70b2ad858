"""Any ``hardware.interface.StereoCamera`` as a ``Tracker``: each grabbed image pair is tracked by
:func:`navigation.tracking.track_frame` into marker poses.

This is how a real stereo rig (``--tracker camera:INDEX``) enters guidance; the twin's rendered
rig (``sim.backends.stereo_tracker``) does the same with rendered images.
"""

from __future__ import annotations

from hardware.interface import StereoCamera, TrackerFrame
from models.markers import LedMarker
from navigation.tracking.pose_fit import MarkerPose
from navigation.tracking.rig import StereoRig
from navigation.tracking.tracker import track_frame


class CameraTracker:
    """Marker poses (``tracker_from_<name>``, mm; ``tracker`` is the left camera) per frame."""

    def __init__(
        self,
        camera: StereoCamera,
        rig: StereoRig,
        markers: dict[str, LedMarker],
        *,
        max_rms_mm: float = 2.0,
        tolerance_mm: float = 3.5,
    ) -> None:
        self.camera, self.rig, self.markers = camera, rig, dict(markers)
        self.max_rms_mm, self.tolerance_mm = max_rms_mm, tolerance_mm

    def poll(self) -> TrackerFrame:
        frame = self.camera.grab()
        found = track_frame(
            frame.left,
            frame.right,
            self.rig,
            self.markers,
            timestamp_s=frame.timestamp_s,
            max_rms_mm=self.max_rms_mm,
            tolerance_mm=self.tolerance_mm,
        )
        poses = {n: r.tracker_from_marker for n, r in found.items() if isinstance(r, MarkerPose)}
        missing = {n: r.reason for n, r in found.items() if not isinstance(r, MarkerPose)}
        return TrackerFrame(timestamp_s=frame.timestamp_s, poses=poses, missing=missing)
