"""A device whose records a listener sees as they pass: a tracker's frames, a C-arm's shots.

A run wraps its devices in :class:`Tee` to log the shots it took or to stream what navigation
saw (``sim.procedure.igtl_feed``) without the controller knowing; every other attribute is the
device's own.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hardware.interface import TrackerFrame, XrayShot

__all__ = ["Tee"]


class Tee:
    """``device`` with each ``poll()`` frame and ``acquire()`` shot handed to ``listener``."""

    def __init__(self, device: Any, listener: Callable[[TrackerFrame | XrayShot], None]) -> None:
        self._device, self._listener = device, listener

    def poll(self) -> TrackerFrame:
        frame = self._device.poll()
        self._listener(frame)
        return frame

    def acquire(self) -> XrayShot:
        shot = self._device.acquire()
        self._listener(shot)
        return shot

    def __getattr__(self, name: str) -> Any:
        return getattr(self._device, name)
