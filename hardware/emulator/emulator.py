"""The firmware emulator: plays :class:`Firmware` over a byte stream, with injected faults.

:class:`RobotEmulator` runs one loop (in a thread from :meth:`start`, or in the caller's with
:meth:`serve`): read bytes, corrupt and drop as the :class:`FaultSpec` says, hand valid frames to
the firmware, tick it every ``tick_s``, and send its replies after ``delay_ms``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Self

import numpy as np

from hardware.emulator.faults import FaultSpec
from hardware.emulator.firmware import ExecutedCommand, Firmware, FirmwareEvent, Outgoing
from hardware.emulator.joints import FirstOrderJoints, JointModel, StuckJoints
from hardware.emulator.streams import ByteStream, StreamClosed
from hardware.protocol import Deframer, Frame, encode_message
from models.robot import LaserRobot

__all__ = ["EmulatorStats", "RobotEmulator"]


@dataclass(frozen=True)
class EmulatorStats:
    """Counts of what happened on the emulated wire."""

    frames_in: int
    frames_bad: int
    frames_dropped_in: int
    frames_out: int
    frames_dropped_out: int
    bytes_corrupted: int
    duplicates: int
    heartbeats: int


class RobotEmulator:
    """Emulated robot firmware on ``stream``.

    Parameters
    ----------
    stream : where the host is (``PtyStream``, ``SocketServerStream`` or any ``ByteStream``).
    robot : the robot whose limits the firmware enforces.
    joint_model : what moves the joints; default :class:`FirstOrderJoints`.  Wrapped in
        :class:`StuckJoints` when the faults name stuck joints.
    faults : wire and servo faults to inject.
    clock : monotonic time source (s); the firmware's and the logs' times are on it.
    tick_s : period (s) of the firmware loop: bounds the watchdog's and the replies' latency.
    """

    def __init__(
        self,
        stream: ByteStream,
        robot: LaserRobot,
        *,
        joint_model: JointModel | None = None,
        faults: FaultSpec | None = None,
        clock: Callable[[], float] = time.monotonic,
        tick_s: float = 0.002,
    ) -> None:
        self.stream = stream
        self.faults = faults or FaultSpec()
        model: JointModel = joint_model if joint_model is not None else FirstOrderJoints()
        if self.faults.stuck:
            model = StuckJoints(model, self.faults.stuck)
        self.clock = clock
        self.tick_s = tick_s
        self.firmware = Firmware(robot, model, now_s=clock())
        self._rng = np.random.default_rng(self.faults.seed)
        self._deframer = Deframer()
        self._outbox: list[tuple[float, bytes]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.closed = threading.Event()
        """Set once the stream is gone (closed by a disconnect fault or by :meth:`stop`)."""
        self._thread: threading.Thread | None = None
        self._frames_in = self._dropped_in = self._frames_out = self._dropped_out = 0
        self._corrupted = 0

    # ---- running --------------------------------------------------------------------------
    def start(self) -> Self:
        """Run the loop in a daemon thread."""
        self._thread = threading.Thread(target=self.serve, name="robot-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """End the loop and close the stream."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def serve(self) -> None:
        """The firmware loop, until :meth:`stop` or the stream closes."""
        try:
            while not self._stop.is_set():
                self._step()
        except StreamClosed:
            pass
        finally:
            self._close()

    def _step(self) -> None:
        now = self.clock()
        wait = self.tick_s
        if self._outbox:
            wait = min(wait, self._outbox[0][0] - now)
        data = self.stream.read(max(0.0, wait))
        if data:
            self._receive(self._corrupt(data))
            if self.closed.is_set():
                return
        with self._lock:
            self._queue(self.firmware.tick(self.clock()))
        self._flush()

    def _receive(self, data: bytes) -> None:
        for item in self._deframer.feed(data):
            if not isinstance(item, Frame):
                continue
            if self._chance(self.faults.drop):
                self._dropped_in += 1
                continue
            self._frames_in += 1
            with self._lock:
                self._queue(self.firmware.receive(item, self.clock()))
            limit = self.faults.disconnect_after
            if limit is not None and self._frames_in >= limit:
                self._close()  # the cable is pulled
                raise StreamClosed(f"disconnected after {limit} frames")

    def _queue(self, replies: list[Outgoing]) -> None:
        due = self.clock() + self.faults.delay_ms / 1000.0
        for seq, reply in replies:
            self._outbox.append((due, encode_message(reply, seq)))

    def _flush(self) -> None:
        now = self.clock()
        while True:
            with self._lock:
                if not self._outbox or self._outbox[0][0] > now:
                    return
                _, wire = self._outbox.pop(0)
            if self._chance(self.faults.drop):
                self._dropped_out += 1
                continue
            self._frames_out += 1
            self.stream.write(self._corrupt(wire))

    def _chance(self, p: float) -> bool:
        return p > 0.0 and bool(self._rng.random() < p)

    def _corrupt(self, data: bytes) -> bytes:
        if self.faults.corrupt <= 0.0:
            return data
        hit = self._rng.random(len(data)) < self.faults.corrupt
        if not hit.any():
            return data
        buf = np.frombuffer(data, dtype=np.uint8).copy()
        buf[hit] ^= self._rng.integers(1, 256, size=int(hit.sum()), dtype=np.uint8)
        self._corrupted += int(hit.sum())
        return buf.tobytes()

    def _close(self) -> None:
        if not self.closed.is_set():
            self.closed.set()
            self.stream.close()

    # ---- looking in -----------------------------------------------------------------------
    def executed(self) -> tuple[ExecutedCommand, ...]:
        """Every command the firmware executed so far, in order (duplicates excluded)."""
        with self._lock:
            return tuple(self.firmware.executed)

    def events(self) -> tuple[FirmwareEvent, ...]:
        with self._lock:
            return tuple(self.firmware.events)

    def stats(self) -> EmulatorStats:
        with self._lock:
            return EmulatorStats(
                frames_in=self._frames_in,
                frames_bad=self._deframer.frames_bad,
                frames_dropped_in=self._dropped_in,
                frames_out=self._frames_out,
                frames_dropped_out=self._dropped_out,
                bytes_corrupted=self._corrupted,
                duplicates=self.firmware.duplicates,
                heartbeats=self.firmware.heartbeats,
            )

    def press_estop(self) -> None:
        with self._lock:
            self._queue(self.firmware.press_estop(self.clock()))

    def release_estop(self) -> None:
        with self._lock:
            self.firmware.release_estop()
