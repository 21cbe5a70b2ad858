"""The per-device flags of ``distalnav run``: ``sim`` or a real device (``hardware.devices``).

The real devices are opened in ``hardware/``; this module only composes what needs navigation:
``--tracker camera:INDEX`` (a side-by-side stereo stream) is tracked by navigation's
``CameraTracker`` with the scenario's stereo camera model as the rig, and ``--tracker ndi:WHERE``
takes the scenario's ``[tracker.ndi]`` tool definitions.  The twin keeps scoring what it can (the
robot it mirrors, or its own); a shot from a real C-arm has no truth in the twin.
"""

from __future__ import annotations

from hardware.devices import open_tracker
from hardware.interface import Clock, Tracker
from models.scenario import NdiTools, ScenarioParts
from navigation.tracking import CameraTracker, StereoRig

TRACKED = ("bone", "robot", "carm")


def real_tracker(
    spec: str, parts: ScenarioParts, clock: Clock, ndi: NdiTools | None = None
) -> Tracker:
    """The tracker of ``--tracker camera:INDEX`` or ``ndi:WHERE``; ValueError for any other."""
    device = open_tracker(spec, (ndi or NdiTools()).rom_files(), clock)
    if isinstance(device, Tracker):
        return device
    markers = {name: parts.markers[name] for name in TRACKED}
    return CameraTracker(device, StereoRig.from_camera(parts.stereo_camera), markers)
