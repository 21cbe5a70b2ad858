"""The one hardware interface: protocols the guidance code drives and the records they return.

Every backend — the MuJoCo twin's in ``sim/backends`` and the real drivers in ``hardware/`` —
implements these ``typing.Protocol`` classes; ``navigation/`` knows no other.  Units follow
DESIGN.md: mm and rad inside, seconds for time.  Each backend stamps its records with its own
:class:`Clock` (the sim's clock is simulated time, a real one ``time.monotonic``), and every device
of one session shares that clock, so ages of records can be compared.

Robot joint vectors are ``(j1_along_mm, j2_across_mm, j3_tilt_rad, j4_arc_rad)`` in the order of
``models.robot.JOINT_NAMES``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import TracebackType
from typing import Protocol, Self, runtime_checkable

import numpy as np

__all__ = [
    "Clock",
    "DeviceError",
    "Devices",
    "DrillSensor",
    "Robot",
    "RobotState",
    "SensorReading",
    "StereoCamera",
    "StereoFrame",
    "Tracker",
    "TrackerFrame",
    "XrayImager",
    "XrayShot",
]


class DeviceError(RuntimeError):
    """A device failed (disconnected, timed out, refused a command); the message says which."""


@dataclass(frozen=True)
class XrayShot:
    """One fluoroscopic exposure.

    ``image`` is (H, W) uint16 detector counts as the imager delivers them (not undistorted);
    ``timestamp_s`` the exposure time on the session clock; ``exposure`` what the imager reports
    of its technique (e.g. ``kvp``, ``mas``), possibly empty; ``source`` names the backend.
    """

    image: np.ndarray
    timestamp_s: float
    exposure: Mapping[str, float] = field(default_factory=dict)
    source: str = ""


@dataclass(frozen=True)
class StereoFrame:
    """A synchronised pair of IR camera images, (H, W) each, and their exposure times (s)."""

    left: np.ndarray
    right: np.ndarray
    timestamp_s: float
    right_timestamp_s: float


@dataclass(frozen=True)
class TrackerFrame:
    """Marker poses of one tracker frame.

    ``poses`` maps a marker name (``bone``, ``robot``, ``carm``, ...) to ``tracker_from_<name>``
    (4, 4, mm); a marker not measured in this frame is absent from ``poses`` and named in
    ``missing`` with the reason.  ``timestamp_s`` is when the frame was measured (the session
    clock, latency already subtracted by the backend when it knows it).
    """

    timestamp_s: float
    poses: Mapping[str, np.ndarray]
    missing: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotState:
    """What the robot reports of itself.

    ``joints`` (4,) are the measured joint values (mm, mm, rad, rad), ``target`` the last
    commanded ones or ``None``; ``moving`` is true until the servos have settled on the target;
    ``fault`` is ``None`` or a short name (``limit``, ``watchdog``, ``estop``, ``stall``,
    ``disconnected``) with ``fault_detail`` saying more.
    """

    joints: tuple[float, float, float, float]
    target: tuple[float, float, float, float] | None
    moving: bool
    laser_on: bool
    fault: str | None
    timestamp_s: float
    fault_detail: str = ""

    @property
    def ok(self) -> bool:
        return self.fault is None


@dataclass(frozen=True)
class SensorReading:
    """The drill's rear laser sensor: is the beam on it, and its relative signal (0..1)."""

    hit: bool
    signal: float
    timestamp_s: float


@runtime_checkable
class Clock(Protocol):
    def now_s(self) -> float:
        """The session clock, seconds."""
        ...


@runtime_checkable
class XrayImager(Protocol):
    def acquire(self) -> XrayShot:
        """Take (or wait for) one shot.  Raises :class:`DeviceError` if none comes."""
        ...


@runtime_checkable
class StereoCamera(Protocol):
    def grab(self) -> StereoFrame:
        """The next synchronised image pair.  Raises :class:`DeviceError` if none comes."""
        ...


@runtime_checkable
class Tracker(Protocol):
    def poll(self) -> TrackerFrame:
        """The latest tracker frame (poses of every marker it sees)."""
        ...


@runtime_checkable
class Robot(Protocol):
    """The 4-DOF laser-guiding robot.  Use as a context manager: leaving it turns the laser off,
    stops and disconnects, whatever happened inside."""

    def connect(self) -> None: ...

    def home(self) -> None:
        """Drive to the reference position; blocks until homed or raises DeviceError."""
        ...

    def move_to(self, joints: tuple[float, float, float, float]) -> None:
        """Command joint targets (mm, mm, rad, rad); returns once accepted, not when reached.
        Targets outside the limits raise ``ValueError`` naming the joint, before anything moves."""
        ...

    def state(self) -> RobotState: ...

    def set_laser(self, on: bool) -> None: ...

    def stop(self) -> None:
        """Stop motion now and turn the laser off."""
        ...

    def disconnect(self) -> None: ...

    def __enter__(self) -> Self: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


@runtime_checkable
class DrillSensor(Protocol):
    def read(self) -> SensorReading: ...


@dataclass(frozen=True)
class Devices:
    """The devices of one session, all on one clock."""

    clock: Clock
    imager: XrayImager
    tracker: Tracker
    robot: Robot
    sensor: DrillSensor
