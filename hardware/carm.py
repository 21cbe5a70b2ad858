"""The real C-arm: ``hardware.interface.XrayImager`` over a video frame grabber or a DICOM folder.

Both deliver (H, W) uint16 shots, bright where more radiation reached the detector (as the twin's
detector counts are), scaled so that the source's full scale maps to 65535: saturation reads the
same whatever the bit depth.  ``invert=True`` flips a source that shows metal bright.
Shots are stamped on the session clock when they are taken from the source.

"""

from __future__ import annotations

import logging
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from hardware.clock import MonotonicClock
from hardware.closing import ClosesOnExit
from hardware.dicom_shot import exposure_from_dataset
from hardware.interface import Clock, DeviceError, XrayShot
from hardware.video import Source, open_capture, to_grey, to_uint16

__all__ = ["DicomFolderImager", "VideoXrayImager"]

log = logging.getLogger(__name__)


class VideoXrayImager(ClosesOnExit):
    """Shots from a frame grabber on the C-arm's video output (or a recorded video of it).

    Each :meth:`acquire` returns the next frame of the capture, grey, 8-bit video scaled to
    uint16 (x 257).  ``exposure`` is empty: analogue video carries no technique.
    """

    def __init__(self, source: Source, *, clock: Clock | None = None, invert: bool = False) -> None:
        self.clock: Clock = clock or MonotonicClock()
        self.invert = invert
        self.name = f"video:{source}"
        self._capture = open_capture(source, "C-arm frame grabber")

    def acquire(self) -> XrayShot:
        if self._capture is None:
            raise DeviceError(f"{self.name}: closed")
        ok, frame = self._capture.read()
        stamp = self.clock.now_s()
        if not ok or frame is None:
            raise DeviceError(f"{self.name}: no frame (end of the video or grabber stopped)")
        grey = to_grey(frame)
        bits = 16 if grey.dtype == np.uint16 else 8
        image = to_uint16(grey, bits)
        if self.invert:
            image = np.iinfo(np.uint16).max - image
        return XrayShot(image=image, timestamp_s=stamp, exposure={}, source=self.name)

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


class DicomFolderImager:
    """Shots from a folder of DICOM files (a C-arm exporting to disk, or a recorded case).

    Each :meth:`acquire` returns the next image not yet delivered, in order of InstanceNumber then
    file name; each frame of a multi-frame file is a shot.  With ``wait_s > 0`` it waits that long
    for a new file to appear before raising DeviceError.  Stored values are scaled to uint16 by
    BitsStored; MONOCHROME1 (low = bright) is flipped to MONOCHROME2.  ``exposure`` holds what the
    header says of the technique and geometry (``hardware.dicom_shot``: ``kvp``, ``mas``, ``ma``,
    ``exposure_time_ms``, ``sid_mm``, the positioner's angles, ...).
    A file that is not readable DICOM (a corrupt ``.dcm``, a note beside the shots) is skipped
    with a warning naming it, and read again only once it has changed (a file still being
    copied in); one with no image (a DICOMDIR) is skipped once, with a note; ``skipped`` lists
    (file name, why).

    Raises DeviceError if ``folder`` is not a folder.
    """

    def __init__(
        self,
        folder: str | Path,
        *,
        clock: Clock | None = None,
        invert: bool = False,
        wait_s: float = 0.0,
        poll_s: float = 0.05,
    ) -> None:
        import pydicom

        self._pydicom = pydicom
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise DeviceError(f"dicom:{self.folder}: not a folder")
        self.clock: Clock = clock or MonotonicClock()
        self.invert = invert
        self.wait_s = wait_s
        self.poll_s = poll_s
        self._seen: set[Path] = set()
        self.skipped: list[tuple[str, str]] = []
        self._unreadable: dict[Path, tuple[int, int]] = {}
        self._pending: deque[tuple[np.ndarray, str, dict[str, float]]] = deque()

    def acquire(self) -> XrayShot:
        deadline = time.monotonic() + self.wait_s
        while not self._pending:
            self._scan()
            if self._pending:
                break
            if time.monotonic() >= deadline:
                waited = f" within {self.wait_s} s" if self.wait_s > 0 else ""
                raise DeviceError(f"dicom:{self.folder}: no new DICOM shot{waited}")
            time.sleep(self.poll_s)
        image, name, exposure = self._pending.popleft()
        return XrayShot(image=image, timestamp_s=self.clock.now_s(), exposure=exposure, source=name)

    def _scan(self) -> None:
        headers = []
        for path in sorted(p for p in self.folder.iterdir() if p.is_file()):
            if path in self._seen:
                continue
            stamp = _stamp(path)
            if self._unreadable.get(path) == stamp:
                continue  # unreadable and unchanged since: said once already
            try:
                ds = self._pydicom.dcmread(path, stop_before_pixels=True)
            except Exception as err:  # pydicom raises many kinds for a file that is not DICOM
                self._unreadable[path] = stamp  # read again if it changes (a copy in progress)
                self.skipped.append((path.name, str(err)))
                log.warning("dicom:%s: skipped, not readable DICOM: %s", path, err)
                continue
            if not hasattr(ds, "Rows"):
                self._seen.add(path)  # DICOM without an image (DICOMDIR, reports)
                self.skipped.append((path.name, "no image in it"))
                log.info("dicom:%s: skipped, no image in it", path)
                continue
            headers.append((_instance(ds), path.name, path))
        for _, _, path in sorted(headers):
            self._seen.add(path)
            self._pending.extend(self._read(path))

    def _read(self, path: Path) -> list[tuple[np.ndarray, str, dict[str, float]]]:
        try:
            ds = self._pydicom.dcmread(path)
            pixels = ds.pixel_array
        except Exception as err:
            raise DeviceError(f"dicom:{path}: cannot read its pixels: {err}") from None
        if int(getattr(ds, "SamplesPerPixel", 1)) != 1:
            raise DeviceError(f"dicom:{path}: not a monochrome image")
        bits = int(getattr(ds, "BitsStored", 16))
        frames = pixels if pixels.ndim == 3 else pixels[np.newaxis]
        flip = (str(getattr(ds, "PhotometricInterpretation", "")) == "MONOCHROME1") != self.invert
        exposure = exposure_from_dataset(ds)
        shots = []
        for i, frame in enumerate(frames):
            if frame.dtype.kind not in "ui":
                raise DeviceError(f"dicom:{path}: pixel type {frame.dtype} is not integer")
            image = to_uint16(np.clip(frame, 0, None), bits)
            if flip:
                image = np.iinfo(np.uint16).max - image
            name = f"dicom:{path.name}" + (f"#{i}" if len(frames) > 1 else "")
            shots.append((image, name, dict(exposure)))
        return shots


def _stamp(path: Path) -> tuple[int, int]:
    """(size in bytes, modification time in ns): what changes while a file is being written."""
    stat = path.stat()
    return stat.st_size, stat.st_mtime_ns


def _instance(ds: Any) -> int:
    try:
        return int(ds.InstanceNumber)
    except (AttributeError, TypeError, ValueError):
        return 2**31
