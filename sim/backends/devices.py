"""The per-device flags of ``distalnav run``: ``sim`` or a real device, each on the session clock.

``--tracker camera:INDEX`` (a capture index or a video path: a side-by-side stereo stream) is
tracked with the scenario's stereo camera model as the rig; ``--tracker ndi:WHERE`` is an NDI
tracker (``hardware.ndi_tracker``: a serial port, a Vega's host, or ``dummy``) with the scenario's
``[tracker.ndi]`` tool definitions; ``--carm video:INDEX`` reads a frame
grabber, ``--carm dicom:DIR`` a folder of DICOM files.  The twin keeps scoring what it can
(the robot it mirrors, or its own); a shot from a real C-arm has no truth in the twin.
"""

from __future__ import annotations

from hardware.interface import Clock, Tracker, XrayImager
from models.scenario import NdiTools, ScenarioParts
from navigation.tracking import CameraTracker, StereoRig

TRACKED = ("bone", "robot", "carm")


def _source(text: str) -> int | str:
    return int(text) if text.isdigit() else text


def real_tracker(
    spec: str, parts: ScenarioParts, clock: Clock, ndi: NdiTools | None = None
) -> Tracker:
    """The tracker of ``--tracker camera:INDEX`` or ``ndi:WHERE``; ValueError for any other."""
    kind, _, where = spec.partition(":")
    if kind == "ndi" and where:
        from hardware.ndi_tracker import NdiTracker

        return NdiTracker(where, (ndi or NdiTools()).rom_files(), clock=clock)
    if kind != "camera" or not where:
        raise ValueError(f"--tracker {spec!r}: expected sim, camera:INDEX or ndi:WHERE")
    from hardware.camera import VideoStereoCamera

    markers = {name: parts.markers[name] for name in TRACKED}
    camera = VideoStereoCamera(_source(where), clock=clock)
    return CameraTracker(camera, StereoRig.from_camera(parts.stereo_camera), markers)


def real_imager(spec: str, clock: Clock) -> XrayImager:
    """The imager of ``--carm video:INDEX`` or ``--carm dicom:DIR``; ValueError otherwise."""
    kind, _, where = spec.partition(":")
    if kind == "video" and where:
        from hardware.carm import VideoXrayImager

        return VideoXrayImager(_source(where), clock=clock)
    if kind == "dicom" and where:
        from hardware.carm import DicomFolderImager

        return DicomFolderImager(where, clock=clock)
    raise ValueError(f"--carm {spec!r}: expected sim, video:INDEX or dicom:DIR")
