"""The detector's blur: OpenCV's Gaussian, computed in one fixed order of IEEE operations."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sim.xray.blur import gaussian_blur, gaussian_taps


def _fixed_order_reference(image: np.ndarray, sigma: float) -> np.ndarray:
    """The same separable sums written in numpy, each output's products added in tap order
    (elementwise multiplies and adds: no reduction, no fused multiply-add)."""
    taps = gaussian_taps(sigma)
    half = taps.size // 2
    out = image.astype(np.float64)
    for axis in (1, 0):
        n = out.shape[axis]
        pad = [(half, half) if a == axis else (0, 0) for a in range(2)]
        padded = np.pad(out, pad, mode="reflect")  # numpy's "reflect" is OpenCV's reflect-101
        acc = np.zeros_like(out)
        for k, w in enumerate(taps):
            part = padded[:, k : k + n] if axis == 1 else padded[k : k + n, :]
            acc = acc + part * w
        out = acc
    return out


@pytest.mark.parametrize("sigma", [0.6, 0.99, 1.7])
def test_the_blur_is_opencvs_gaussian(sigma):
    image = np.random.default_rng(3).random((40, 57))
    expected = cv2.GaussianBlur(image, (0, 0), sigma)
    np.testing.assert_allclose(gaussian_blur(image, sigma), expected, rtol=0, atol=1e-7)


@pytest.mark.parametrize("sigma", [0.6, 0.99, 2.5])
def test_the_compiled_blur_is_the_fixed_order_sum_bit_for_bit(sigma):
    """Bit-equal to numpy's elementwise sums: the compiled loops neither reorder the sums nor
    fuse the multiply-adds, so no CPU's SIMD path or FMA can change a bit."""
    image = np.exp(-3.0 * np.random.default_rng(4).random((64, 96)))
    np.testing.assert_array_equal(gaussian_blur(image, sigma), _fixed_order_reference(image, sigma))


def test_the_taps_are_opencvs_and_bad_input_is_refused():
    np.testing.assert_allclose(
        gaussian_taps(1.2), cv2.getGaussianKernel(11, 1.2, cv2.CV_32F).ravel(), rtol=0, atol=1e-7
    )
    with pytest.raises(ValueError, match="sigma must be positive"):
        gaussian_blur(np.zeros((8, 8)), 0.0)
    with pytest.raises(ValueError, match="smaller than the kernel"):
        gaussian_blur(np.zeros((4, 40)), 1.5)
    with pytest.raises(ValueError, match="2-D image"):
        gaussian_blur(np.zeros(40), 1.0)
