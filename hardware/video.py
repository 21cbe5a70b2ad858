"""OpenCV capture shared by the camera and C-arm backends: opening a source, reading grey frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hardware.interface import DeviceError

__all__ = ["Source", "open_capture", "to_grey", "to_uint16"]

Source = int | str | Path
"""A capture device index (``0``, or the string ``"0"``) or a video file path (or URL)."""


def open_capture(source: Source, what: str) -> cv2.VideoCapture:
    """An opened ``cv2.VideoCapture`` on ``source``; DeviceError naming ``what`` if it cannot be
    opened."""
    target: int | str = source
    if isinstance(source, Path):
        target = str(source)
    elif isinstance(source, str) and source.isdigit():
        target = int(source)
    capture = cv2.VideoCapture(target)
    if not capture.isOpened():
        capture.release()
        raise DeviceError(f"{what} {source!r}: cannot open the capture")
    return capture


def to_grey(frame: np.ndarray) -> np.ndarray:
    """A (H, W) single-channel view of a captured frame ((H, W), (H, W, 1), BGR or BGRA)."""
    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    if frame.ndim == 3 and frame.shape[2] == 4:
        return cv2.cvtColor(frame, cv2.COLOR_BGRA2GRAY)
    raise DeviceError(f"unexpected frame shape {frame.shape}")


def to_uint16(image: np.ndarray, bits: int) -> np.ndarray:
    """``image`` of ``bits``-bit unsigned values scaled to uint16 so that full scale
    (``2**bits - 1``) maps to 65535: saturation reads the same whatever the source's depth."""
    if not 1 <= bits <= 16:
        raise ValueError(f"bits must be 1..16, got {bits}")
    full = (1 << bits) - 1
    values = np.clip(image.astype(np.uint32), 0, full)
    return ((values * 65535 + full // 2) // full).astype(np.uint16)
