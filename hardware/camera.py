"""The real stereo camera: a ``hardware.interface.StereoCamera`` over OpenCV capture.

Either one capture delivering both views side by side (left half, right half: how many USB
stereo rigs and recorded stereo videos come), or two captures, one per view.  Frames come out
(H, W) grey, as the IR tracker wants them, with the dtype the capture delivers (uint8 mostly).
"""

from __future__ import annotations

import numpy as np

from hardware.clock import MonotonicClock
from hardware.closing import ClosesOnExit
from hardware.interface import Clock, DeviceError, StereoFrame
from hardware.video import Source, open_capture, to_grey

__all__ = ["VideoStereoCamera"]


class VideoStereoCamera(ClosesOnExit):
    """Stereo pairs from ``source`` (side by side), or from ``source`` and ``right_source``.

    Parameters
    ----------
    source : capture index or video path; the left camera, or both side by side.
    right_source : the right camera's capture, when the views come separately.
    clock : stamps the frames (s); default ``time.monotonic``.  The side-by-side views share one
        stamp; two captures are grabbed back to back and stamped each.
    swap : the left view is the right half (or ``right_source``).
    """

    def __init__(
        self,
        source: Source,
        right_source: Source | None = None,
        *,
        clock: Clock | None = None,
        swap: bool = False,
    ) -> None:
        self.clock: Clock = clock or MonotonicClock()
        self.swap = swap
        self.name = f"camera {source!r}" + (f" + {right_source!r}" if right_source else "")
        self._captures = [open_capture(source, "camera")]
        if right_source is not None:
            try:
                self._captures.append(open_capture(right_source, "camera"))
            except DeviceError:
                self.close()
                raise

    def grab(self) -> StereoFrame:
        """The next pair.  Raises DeviceError when the capture gives no frame (the video ended,
        the device stopped) or a side-by-side frame of odd width."""
        if not self._captures:
            raise DeviceError(f"{self.name}: closed")
        stamps = []
        for capture in self._captures:  # grab all first: the views are as close as they can be
            if not capture.grab():
                raise DeviceError(f"{self.name}: no frame (end of the video or device stopped)")
            stamps.append(self.clock.now_s())
        views = []
        for capture in self._captures:
            ok, frame = capture.retrieve()
            if not ok or frame is None:
                raise DeviceError(f"{self.name}: frame could not be decoded")
            views.append(to_grey(frame))
        if len(views) == 1:
            left, right = _split(views[0], self.name)
            stamps.append(stamps[0])
        else:
            left, right = views
        if self.swap:
            left, right, stamps = right, left, stamps[::-1]
        return StereoFrame(
            left=left, right=right, timestamp_s=stamps[0], right_timestamp_s=stamps[1]
        )

    def close(self) -> None:
        for capture in self._captures:
            capture.release()
        self._captures = []


def _split(frame: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    width = frame.shape[1]
    if width % 2:
        raise DeviceError(f"{name}: side-by-side frame of odd width {width}")
    half = width // 2
    return np.ascontiguousarray(frame[:, :half]), np.ascontiguousarray(frame[:, half:])
