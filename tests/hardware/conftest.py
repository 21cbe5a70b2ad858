"""Shared fixtures of the hardware tests: the catalogue robot, and an emulator on a real pty."""

from __future__ import annotations

import pytest

from hardware.emulator import FaultSpec, PtyStream, RobotEmulator
from models.catalogue import load_part


@pytest.fixture(scope="session")
def robot():
    return load_part("robots", "bartlab_4dof")


@pytest.fixture
def emulator_factory(robot):
    """``make(faults="")`` starts an emulator on a fresh pty; returns (emulator, pty path)."""
    started: list[RobotEmulator] = []

    def make(faults: str = "", **kwargs) -> tuple[RobotEmulator, str]:
        pty = PtyStream()
        emulator = RobotEmulator(pty, robot, faults=FaultSpec.parse(faults), **kwargs).start()
        started.append(emulator)
        return emulator, pty.path

    yield make
    for emulator in started:
        emulator.stop()
