"""Opening the real devices from their command-line specs, each on the session clock.

``--carm video:INDEX`` (a frame grabber, or a recorded video) or ``dicom:DIR`` (a folder of DICOM
shots); ``--tracker ndi:WHERE`` (``hardware.ndi_tracker``: a serial port, a Vega's host, or
``dummy``) with each marker's .rom file, or ``camera:INDEX`` (the stereo camera's raw frames: the
tracking of its images is navigation's, composed by the caller); ``--robot serial:URL`` (the
serial driver: a device path, ``socket://HOST:PORT``, or any pyserial URL).  A spec of another
kind is a ValueError naming the flag and what it takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from hardware.interface import Clock, Robot, StereoCamera, Tracker, XrayImager
from models.robot import LaserRobot

CARM_SPECS = "sim, video:INDEX or dicom:DIR"
TRACKER_SPECS = "sim, camera:INDEX or ndi:WHERE"


def _source(text: str) -> int | str:
    return int(text) if text.isdigit() else text


def open_carm(spec: str, clock: Clock) -> XrayImager:
    """The C-arm of ``--carm video:INDEX`` or ``dicom:DIR``."""
    kind, _, where = spec.partition(":")
    if kind == "video" and where:
        from hardware.carm import VideoXrayImager

        return VideoXrayImager(_source(where), clock=clock)
    if kind == "dicom" and where:
        from hardware.carm import DicomFolderImager

        return DicomFolderImager(where, clock=clock)
    raise ValueError(f"--carm {spec!r}: expected {CARM_SPECS}")


def open_tracker(
    spec: str, rom_files: Mapping[str, str | Path], clock: Clock
) -> Tracker | StereoCamera:
    """The tracker of ``--tracker ndi:WHERE`` (poses), or the stereo camera of ``camera:INDEX``
    (images, for navigation's ``CameraTracker``)."""
    kind, _, where = spec.partition(":")
    if kind == "ndi" and where:
        from hardware.ndi_tracker import NdiTracker

        return NdiTracker(where, rom_files, clock=clock)
    if kind == "camera" and where:
        from hardware.camera import VideoStereoCamera

        return VideoStereoCamera(_source(where), clock=clock)
    raise ValueError(f"--tracker {spec!r}: expected {TRACKER_SPECS}")


def open_robot(spec: str, robot: LaserRobot) -> Robot:
    """The robot of ``--robot serial:URL`` (not yet connected)."""
    kind, _, where = spec.partition(":")
    if kind == "serial" and where:
        from hardware.serial_robot.driver import SerialRobot

        return SerialRobot(where, robot)
    raise ValueError(f"--robot {spec!r}: expected sim or serial:URL")
