"""The OpenCV stereo camera, reading short videos written in the test's tmp_path."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hardware.camera import VideoStereoCamera
from hardware.interface import DeviceError, StereoCamera


class TickClock:
    def __init__(self):
        self.t = 0.0

    def now_s(self):
        self.t += 0.01
        return self.t


def write_video(path, frames):
    """Lossless (FFV1) grey video of ``frames`` (each (H, W) uint8)."""
    h, w = frames[0].shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (w, h), False)
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()


def patterns(n, h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (h, w), dtype=np.uint8) for _ in range(n)]


def test_side_by_side_video(tmp_path):
    frames = patterns(3, w=128)
    write_video(tmp_path / "sbs.avi", frames)
    with VideoStereoCamera(tmp_path / "sbs.avi", clock=TickClock()) as camera:
        assert isinstance(camera, StereoCamera)
        for expected in frames:
            pair = camera.grab()
            assert pair.left.shape == pair.right.shape == (48, 64)
            np.testing.assert_array_equal(pair.left, expected[:, :64])
            np.testing.assert_array_equal(pair.right, expected[:, 64:])
            assert pair.right_timestamp_s == pair.timestamp_s
        with pytest.raises(DeviceError, match="no frame"):
            camera.grab()


def test_two_captures_swapped(tmp_path):
    left, right = patterns(2, seed=1), patterns(2, seed=2)
    write_video(tmp_path / "l.avi", left)
    write_video(tmp_path / "r.avi", right)
    camera = VideoStereoCamera(str(tmp_path / "r.avi"), tmp_path / "l.avi", swap=True)
    pair = camera.grab()
    np.testing.assert_array_equal(pair.left, left[0])
    np.testing.assert_array_equal(pair.right, right[0])
    assert 0.0 <= pair.timestamp_s - pair.right_timestamp_s < 0.5  # left grabbed second
    camera.close()
    with pytest.raises(DeviceError, match="closed"):
        camera.grab()


def test_colour_video_comes_out_grey(tmp_path):
    h, w = 32, 64
    writer = cv2.VideoWriter(str(tmp_path / "c.avi"), cv2.VideoWriter_fourcc(*"FFV1"), 30, (w, h))
    frame = np.zeros((h, w, 3), np.uint8)
    frame[:, :, 2] = 200  # red in BGR
    writer.write(frame)
    writer.release()
    pair = VideoStereoCamera(tmp_path / "c.avi").grab()
    assert pair.left.ndim == 2
    assert pair.left.mean() == pytest.approx(0.299 * 200, abs=1.5)


def test_missing_source_is_a_device_error(tmp_path):
    with pytest.raises(DeviceError, match="cannot open"):
        VideoStereoCamera(tmp_path / "nothing.avi")


def test_odd_width_side_by_side_is_refused():
    # Video files come out of OpenCV with even widths; a live capture may not.
    from hardware.camera import _split

    with pytest.raises(DeviceError, match="odd width 65"):
        _split(np.zeros((4, 65), np.uint8), "camera 0")
