"""The robot firmware emulator: the firmware's rules (``firmware``), the joints behind it
(``joints``), injected faults (``faults``), the streams it serves (``streams``), the loop that
ties them (``emulator``) and ``distalnav emulate-robot`` (``cli``)."""

from hardware.emulator.emulator import EmulatorStats, RobotEmulator
from hardware.emulator.faults import FaultSpec, FaultSpecError
from hardware.emulator.firmware import ExecutedCommand, Firmware, FirmwareConfig, FirmwareEvent
from hardware.emulator.joints import FirstOrderJoints, JointModel, StuckJoints
from hardware.emulator.streams import ByteStream, PtyStream, SocketServerStream, StreamClosed

__all__ = [
    "ByteStream",
    "EmulatorStats",
    "ExecutedCommand",
    "FaultSpec",
    "FaultSpecError",
    "Firmware",
    "FirmwareConfig",
    "FirmwareEvent",
    "FirstOrderJoints",
    "JointModel",
    "PtyStream",
    "RobotEmulator",
    "SocketServerStream",
    "StreamClosed",
    "StuckJoints",
]
