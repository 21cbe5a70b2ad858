"""What a run shows over OpenIGTLink (``distalnav run --igtl``), as navigation sees it.

After every controller cycle the feed sends, through ``hardware.igtl.IgtlServer``:

- ``<Name>MarkerToTracker`` for each marker the tracker measured in that cycle's frame (none for a
  missing one);
- ``Hole<Name>ToTracker`` for each recovered hole and ``TargetToTracker`` for the one being
  guided (z along the hole's axis, origin at its centre), while the bone marker is tracked;
- ``LaserToTracker`` (z along the beam, origin at the emitter's axis point) only while the laser
  is on: navigation's measured beam through the registration and the robot marker;
- ``FluoroShot``, each new shot as an IMAGE placed on its detector plane in the tracker frame
  (the calibrated ``K``, the design's source-to-image distance, ``carm_marker_from_xray`` and
  the C-arm marker's pose; raw pixels, distortion not removed), when the C-arm marker is tracked;
- ``GuidanceState``, a STRING of the controller's state and reason, whenever either changes.

Everything is what navigation knows (the tracker's frames, the calibration, the registration,
the recovery), never the twin's truth, so a bench run streams the same.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hardware.igtl import IgtlServer, plus_name
from hardware.interface import Devices, TrackerFrame, XrayShot
from hardware.tee import Tee
from navigation.geometry import Axis
from navigation.guidance.controller import Cycle, GuidanceController
from sim.scene.shapes import frame_from_axes

TRACKER = "tracker"


class IgtlFeed:
    """Tees the run's tracker and C-arm, and sends what the last cycle knew (module doc)."""

    def __init__(self, server: IgtlServer, source_to_image_mm: float) -> None:
        self.server = server
        self.source_to_image_mm = source_to_image_mm
        self._frame: TrackerFrame | None = None
        self._shots: list[XrayShot] = []
        self._state: tuple[str, str] | None = None

    def watch(self, devices: Devices) -> Devices:
        """``devices`` with the tracker and the C-arm seen by the feed."""
        return replace(
            devices, tracker=Tee(devices.tracker, self.saw), imager=Tee(devices.imager, self.saw)
        )

    def saw(self, record: TrackerFrame | XrayShot) -> None:
        if isinstance(record, TrackerFrame):
            self._frame = record
        else:
            self._shots.append(record)

    def after(self, controller: GuidanceController, cycle: Cycle) -> None:
        """Send what ``cycle`` left (called after each controller step)."""
        poses = dict(self._frame.poses) if self._frame is not None else {}
        for name, pose in poses.items():
            self.server.send_transform(plus_name(f"{name}_marker", TRACKER), pose)
        self._send_holes(controller, poses.get("bone"))
        if cycle.laser_on and controller.beam_robot_base is not None and "robot" in poses:
            tracker_from_base = poses["robot"] @ controller.robot_marker_from_robot_base
            self.server.send_transform(
                "LaserToTracker", tracker_from_base @ _pose(controller.beam_robot_base)
            )
        for shot in self._shots:
            self._send_shot(controller, shot, poses.get("carm"))
        self._shots.clear()
        state = (str(cycle.state), cycle.reason)
        if state != self._state:
            self._state = state
            text = state[0] + (f": {state[1]}" if state[1] else "")
            self.server.send_string("GuidanceState", text)

    def _send_holes(self, controller: GuidanceController, tracker_from_bone) -> None:
        if tracker_from_bone is None:
            return
        current = controller.target
        for target in controller.targets:
            pose = tracker_from_bone @ _pose(target.axis_bone_marker)
            self.server.send_transform(plus_name(f"hole_{target.name}", TRACKER), pose)
            if current is not None and target.name == current.name:
                self.server.send_transform("TargetToTracker", pose)

    def _send_shot(self, controller, shot: XrayShot, tracker_from_carm) -> None:
        if tracker_from_carm is None:
            return
        imaging = controller.imaging
        ijk_to_xray = detector_plane(imaging.K, self.source_to_image_mm)
        ijk_to_tracker = tracker_from_carm @ imaging.carm_marker_from_xray @ ijk_to_xray
        self.server.send_image("FluoroShot", shot.image, ijk_to_tracker)


def detector_plane(K: np.ndarray, source_to_image_mm: float) -> np.ndarray:
    """(4, 4) pixel (column, row, slice) -> ``xray`` (mm): the image on the plane z = SID, each
    pixel where its ray through the pinhole ``K`` meets the plane."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    sx, sy = source_to_image_mm / fx, source_to_image_mm / fy
    return np.array(
        [
            [sx, 0.0, 0.0, -cx * sx],
            [0.0, sy, 0.0, -cy * sy],
            [0.0, 0.0, 1.0, source_to_image_mm],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _pose(axis: Axis) -> np.ndarray:
    """(4, 4) a frame with z along ``axis`` and its origin at the axis's point (mm), in the
    axis's frame; x along that frame's basis vector most across the axis."""
    z = axis.direction
    hint = np.eye(3)[int(np.argmin(np.abs(z)))]
    return frame_from_axes(hint - z * (hint @ z), z, axis.point_mm)
