"""An NDI tracker (Polaris, Vega, Aurora) as a ``hardware.interface.Tracker``.

Through scikit-surgerynditracker (``sksurgerynditracker.nditracker.NDITracker``, on NDI's
``ndicapi``): each :meth:`NdiTracker.poll` takes one frame and returns the pose of every marker
whose tool definition (.rom) was loaded, ``tracker_from_<marker>`` in mm.  A tool the device
reports MISSING or DISABLED (the package gives NaN), or whose fit error exceeds
``max_quality_mm``, is ``Missing`` with the reason.  NDI's frame number (60 Hz) says whether a
frame is new: a frame number that has not moved since the last poll keeps the earlier frame's
timestamp, so the controller's staleness check sees its age.

``where`` says which device: a serial port (``/dev/ttyUSB0``, ``COM3``; a Polaris, or an Aurora
with ``kind="aurora"``), a host or ``host:port`` (a Vega on the network, port 8765 by default), or
``dummy`` (the package's own offline mode: every tool reported missing, for wiring a bench
without the device).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hardware.clock import MonotonicClock
from hardware.closing import ClosesOnExit
from hardware.interface import Clock, DeviceError, TrackerFrame

__all__ = ["NdiTracker", "ndi_configuration"]

NDI_FRAME_HZ = 60.0  # the frame number's rate (NDI's API guide)
MAX_QUALITY_MM = 0.5  # a tool's reported fit error above this is not a pose


def ndi_configuration(where: str, rom_files: Mapping[str, str | Path], kind: str = "") -> dict:
    """scikit-surgerynditracker's configuration for ``where`` (module doc) and the tools' .rom
    files, in marker order; ValueError for an empty ``where`` or a .rom file that is missing."""
    if not where:
        raise ValueError("--tracker ndi:WHERE: say the serial port, the host or dummy")
    roms = [str(path) for path in rom_files.values()]
    for marker, path in rom_files.items():
        if not Path(path).is_file():
            raise ValueError(f"tracker.ndi.{marker}_rom = {str(path)!r}: no such file")
    if where == "dummy":
        return {"tracker type": "dummy", "romfiles": roms}
    if kind == "aurora":
        return {"tracker type": "aurora", "serial port": where}
    if where.startswith(("/dev/", "COM")):
        return {"tracker type": "polaris", "serial port": where, "romfiles": roms}
    host, _, port = where.partition(":")
    return {"tracker type": "vega", "ip address": host, "port": int(port or 8765), "romfiles": roms}


class NdiTracker(ClosesOnExit):
    """Marker poses from an NDI tracker (module doc); use as a context manager."""

    def __init__(
        self,
        where: str,
        rom_files: Mapping[str, str | Path],
        *,
        clock: Clock | None = None,
        kind: str = "",
        max_quality_mm: float = MAX_QUALITY_MM,
    ) -> None:
        try:
            from sksurgerynditracker.nditracker import NDITracker
        except ImportError:
            raise ImportError(
                "an NDI tracker needs scikit-surgerynditracker: pip install '.[ndi]'"
            ) from None

        if not rom_files:
            raise ValueError("an NDI tracker needs a .rom file per marker: [tracker.ndi] *_rom")
        self.clock: Clock = clock or MonotonicClock()
        self.name = f"ndi:{where}"
        self.markers = tuple(rom_files)
        self.max_quality_mm = max_quality_mm
        try:
            self._ndi: Any = NDITracker(ndi_configuration(where, rom_files, kind))
            if where != "dummy":  # the dummy has no device to start
                self._ndi.start_tracking()
        except (OSError, KeyError, ValueError) as exc:
            raise DeviceError(f"{self.name}: {exc}") from None
        self._last_frame_number: int | None = None
        self._last_stamp = 0.0

    def poll(self) -> TrackerFrame:
        if self._ndi is None:
            raise DeviceError(f"{self.name}: closed")
        try:
            _, _, frame_numbers, tracking, quality = self._ndi.get_frame()
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: {exc}") from None
        stamp = self._stamp(frame_numbers)
        poses: dict[str, np.ndarray] = {}
        missing: dict[str, str] = {}
        # the package returns the tools in the order of their .rom files
        for name, matrix, error_mm in zip(self.markers, tracking, quality, strict=True):
            why = self._refusal(np.asarray(matrix, dtype=float), float(error_mm))
            if why:
                missing[name] = why
            else:
                poses[name] = np.asarray(matrix, dtype=float)
        return TrackerFrame(timestamp_s=stamp, poses=poses, missing=missing)

    def _refusal(self, matrix: np.ndarray, error_mm: float) -> str:
        if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
            return f"{self.name}: tool not seen (MISSING or DISABLED)"
        if math.isfinite(error_mm) and error_mm > self.max_quality_mm:
            return f"{self.name}: tool fit error {error_mm:.2f} mm over {self.max_quality_mm} mm"
        return ""

    def _stamp(self, frame_numbers) -> float:
        """The session time of a new frame; the earlier frame's for a repeated frame number."""
        numbers = [int(n) for n in frame_numbers if n is not None and np.isfinite(n)]
        number = max(numbers) if numbers else None
        if number is not None and number == self._last_frame_number:
            return self._last_stamp
        self._last_frame_number = number
        self._last_stamp = self.clock.now_s()
        return self._last_stamp

    def close(self) -> None:
        if self._ndi is not None:
            self._ndi.close()
            self._ndi = None
