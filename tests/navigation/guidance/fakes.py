"""Fake devices for the guidance controller: exact, instant, and scriptable from a test."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hardware.interface import (
    DeviceError,
    Devices,
    RobotState,
    SensorReading,
    TrackerFrame,
    XrayShot,
)


@dataclass
class FakeClock:
    t: float = 0.0

    def now_s(self) -> float:
        return self.t


@dataclass
class FakeTracker:
    clock: FakeClock
    poses: dict[str, np.ndarray]
    hidden: set[str] = field(default_factory=set)
    delay_s: float = 0.0

    def poll(self) -> TrackerFrame:
        seen = {k: v for k, v in self.poses.items() if k not in self.hidden}
        missing = {k: "covered" for k in self.hidden}
        return TrackerFrame(self.clock.now_s() - self.delay_s, seen, missing)


@dataclass
class FakeRobot:
    """Reaches every commanded target at once."""

    clock: FakeClock
    joints: tuple = (0.0, 0.0, 0.0, 0.0)
    target: tuple | None = None
    laser_on: bool = False
    fault: str | None = None
    laser_history: list = field(default_factory=list)

    def connect(self) -> None: ...

    def home(self) -> None: ...

    def move_to(self, joints) -> None:
        if self.fault:
            raise DeviceError("fault")
        self.target = tuple(joints)
        self.joints = tuple(joints)

    def state(self) -> RobotState:
        return RobotState(
            self.joints, self.target, False, self.laser_on, self.fault, self.clock.now_s()
        )

    def set_laser(self, on: bool) -> None:
        if on and self.fault:
            raise DeviceError("fault")
        self.laser_on = on
        self.laser_history.append((self.clock.now_s(), on))

    def stop(self) -> None:
        self.laser_on = False

    def disconnect(self) -> None: ...

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


@dataclass
class FakeImager:
    clock: FakeClock
    n_shots: int = 0

    def acquire(self) -> XrayShot:
        self.n_shots += 1
        return XrayShot(np.zeros((8, 8), np.uint16), self.clock.now_s())


@dataclass
class FakeSensor:
    clock: FakeClock
    hit: bool = False

    def read(self) -> SensorReading:
        return SensorReading(self.hit, float(self.hit), self.clock.now_s())


def fake_devices(poses: dict[str, np.ndarray]) -> Devices:
    clock = FakeClock()
    return Devices(
        clock=clock,
        imager=FakeImager(clock),
        tracker=FakeTracker(clock, dict(poses)),
        robot=FakeRobot(clock),
        sensor=FakeSensor(clock),
    )
