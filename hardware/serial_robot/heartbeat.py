"""The host's heartbeat: a daemon thread that keeps the firmware's watchdog fed."""

from __future__ import annotations

import threading

from hardware.interface import DeviceError
from hardware.protocol import Heartbeat as HeartbeatMessage
from hardware.serial_robot.link import Link

__all__ = ["Heartbeat"]


class Heartbeat:
    """Sends a HEARTBEAT frame on ``link`` every ``period_s`` seconds until stopped or the link
    is lost (then :attr:`error` says why).  HEARTBEAT is never answered, so it needs no slot in
    the link's stop-and-wait traffic and keeps its pace while a command waits for a reply."""

    def __init__(self, link: Link, period_s: float) -> None:
        if period_s <= 0.0:
            raise ValueError(f"heartbeat period must be positive, got {period_s}")
        self.link = link
        self.period_s = period_s
        self.error: DeviceError | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="robot-heartbeat", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            try:
                self.link.send(HeartbeatMessage())
            except DeviceError as err:
                self.error = err
                return
