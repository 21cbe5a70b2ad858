"""Seed 000's plate protocol on the devices: the operator places the plate, the tracker averages,
the C-arm shoots; a pose that fails its checks is taken again.

Whatever the devices (``hardware.interface``: the twin's, or a C-arm and a tracker on the bench),
:func:`acquire_plate_shots` asks the :class:`Operator` for each pose ("place the plate ...") and
waits until it is done, averages ``tracker_frames`` frames of the plate and C-arm markers (10 s
at 60 Hz), then takes the shot.  A pose whose markers were missing in more than
``max_missing_fraction`` of the frames, whose shot failed, or whose shot shows fewer than
``min_beads`` beads is retaken, up to ``max_retakes`` times, with the reason told to the
operator; a pose that still fails stops the calibration with its reasons.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.interface import Clock, DeviceError, Tracker, XrayImager
from navigation.calibration.beads import detect_beads
from navigation.calibration.procedure import CalibrationError, PlateShot
from navigation.geometry import make_transform

MARKERS = ("plate", "carm")
MAX_POLLS_PER_FRAME = 3  # polls that may bring no new frame, per frame averaged


class Operator(Protocol):
    """Whoever moves the plate: a person at a console, or the twin's technician."""

    def request(self, instruction: str) -> None:
        """Ask for ``instruction`` to be done; return once it is."""
        ...

    def tell(self, message: str) -> None:
        """Say ``message`` (progress, a retake's reason)."""
        ...


@dataclass(frozen=True)
class PlateAcquisition:
    """How the plate poses are acquired (seed 000: 8 poses, about 200 points)."""

    n_poses: int = 8
    tracker_frames: int = 600  # averaged per pose: 10 s at 60 Hz
    max_missing_fraction: float = 0.1  # of the frames, either marker missing
    min_beads: int = 10  # beads a usable shot shows
    max_retakes: int = 2  # per pose


@dataclass(frozen=True)
class TrackerFeed:
    """A tracker, the session clock it stamps on, and a wait of one tracker period (on the bench
    a sleep; in the twin, simulated time)."""

    tracker: Tracker
    clock: Clock
    next_frame: Callable[[], None]


@dataclass(frozen=True)
class _Devices:
    imager: XrayImager
    feed: TrackerFeed


def acquire_plate_shots(
    imager: XrayImager,
    tracker: Tracker,
    clock: Clock,
    operator: Operator,
    next_frame: Callable[[], None],
    acquisition: PlateAcquisition = PlateAcquisition(),
) -> list[PlateShot]:
    """The plate shots of ``acquisition.n_poses`` poses (module doc).

    ``clock`` is the devices' session clock; ``next_frame`` waits one tracker period (on the
    bench a sleep; in the twin, simulated time).  Raises CalibrationError naming the pose that
    failed every take, and why.
    """
    devices = _Devices(imager, TrackerFeed(tracker, clock, next_frame))
    shots = []
    for pose in range(1, acquisition.n_poses + 1):
        shots.append(_one_pose(pose, devices, operator, acquisition))
        operator.tell(f"pose {pose} of {acquisition.n_poses} taken")
    return shots


def _one_pose(pose: int, devices: _Devices, operator: Operator, acquisition) -> PlateShot:
    reasons = []
    for take in range(1 + acquisition.max_retakes):
        again = f" (take {take + 1})" if take else ""
        operator.request(
            f"place the calibration plate in pose {pose} of {acquisition.n_poses}{again}: beads "
            "toward the source, tilted up to 30 deg, both markers in the tracker's view; hold it "
            "still"
        )
        try:
            return _take(devices, acquisition)
        except (CalibrationError, DeviceError) as exc:
            reasons.append(str(exc))
            operator.tell(f"pose {pose}: {exc}; take it again")
    raise CalibrationError(f"pose {pose} failed {len(reasons)} takes: {'; '.join(reasons)}")


def _take(devices: _Devices, acquisition: PlateAcquisition) -> PlateShot:
    poses = averaged_poses(
        devices.feed, MARKERS, acquisition.tracker_frames, acquisition.max_missing_fraction
    )
    shot = devices.imager.acquire()
    found = len(detect_beads(shot.image).centres_px)
    if found < acquisition.min_beads:
        raise CalibrationError(f"the shot shows {found} beads, fewer than {acquisition.min_beads}")
    return PlateShot(shot.image, poses["plate"], poses["carm"])


def averaged_poses(
    feed: TrackerFeed, names: tuple[str, ...], frames: int, max_missing_fraction: float
) -> dict[str, np.ndarray]:
    """The mean ``tracker_from_<name>`` (4, 4, mm) of each marker over ``frames`` new frames
    (rotations by scipy's chordal mean); CalibrationError if one was missing in more than
    ``max_missing_fraction`` of them.

    Only frames measured after the averaging started count (one from before shows the plate
    where it was), each once (a tracker polled faster than its rate repeats a frame)."""
    seen: dict[str, list[np.ndarray]] = {name: [] for name in names}
    why: dict[str, str] = {}
    feed.next_frame()
    feed.tracker.poll()  # the tracker's first frame after a pause: from before it, or none yet
    start, last, used = feed.clock.now_s(), None, 0
    for _ in range(MAX_POLLS_PER_FRAME * frames):
        if used == frames:
            break
        feed.next_frame()
        frame = feed.tracker.poll()
        if frame.timestamp_s <= start or frame.timestamp_s == last:
            continue
        last, used = frame.timestamp_s, used + 1
        for name in names:
            if name in frame.poses:
                seen[name].append(np.asarray(frame.poses[name], dtype=float))
            else:
                why[name] = frame.missing.get(name, "not in the frame")
    if used < frames:
        raise CalibrationError(f"the tracker gave {used} new frames of the {frames} wanted")
    least = int(np.ceil((1.0 - max_missing_fraction) * used))
    for name, poses in seen.items():
        if len(poses) < least:
            raise CalibrationError(
                f"the {name} marker was tracked in {len(poses)} of {used} frames: {why[name]}"
            )
    return {name: _mean_pose(np.array(poses)) for name, poses in seen.items()}


def _mean_pose(poses: np.ndarray) -> np.ndarray:
    rotation = Rotation.from_matrix(poses[:, :3, :3]).mean().as_matrix()
    return make_transform(rotation, poses[:, :3, 3].mean(axis=0))
