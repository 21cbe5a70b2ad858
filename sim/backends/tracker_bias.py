"""A tracker unit's static LED-position error: smooth over its working volume, fixed per unit.

Real optical trackers are not unbiased: their calibration leaves a position-dependent error that
a static marker keeps however many frames are averaged, larger along the viewing direction than
across it (Wiles et al., SPIE 5367, 2004; docs/models.md).  The twin draws one such field per
unit from the profile's ``bias_seed``: a sum of random Fourier features (wave vectors from a
Gaussian of 1 / ``bias_length_mm``, so the field is correlated over that length), its across
(x, y) and depth (z) components scaled so that over the working volume (depth ``min_range_mm``
to ``max_range_mm``, 800 mm across) the 3-D RMS is ``bias_rms_mm`` and the depth RMS is
``bias_depth_ratio`` times each across one.  Points and errors in the ``tracker`` frame, mm.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from models.tracker import PoseNoiseTracker

__all__ = ["BiasField", "bias_field"]

MODES = 64  # random Fourier features of the field
VOLUME_SAMPLES = 4096  # points of the working volume its scale is set on
HALF_WIDTH_MM = 400.0  # the working volume's half extent across the viewing direction


@dataclass(frozen=True)
class BiasField:
    """``at(points)``: the static error (n, 3) at ``points`` (n, 3), ``tracker`` frame, mm."""

    wave_per_mm: np.ndarray  # (MODES, 3)
    phase: np.ndarray  # (MODES,)
    weight_mm: np.ndarray  # (MODES, 3): each mode's amplitude per axis

    def at(self, points_mm: np.ndarray) -> np.ndarray:
        basis = np.cos(np.asarray(points_mm, float) @ self.wave_per_mm.T + self.phase)
        return basis @ self.weight_mm


def bias_field(profile: PoseNoiseTracker) -> BiasField | None:
    """The unit's field (None where ``bias_rms_mm`` is 0); the same for one profile."""
    if profile.bias_rms_mm == 0.0:
        return None
    return _field(
        profile.bias_rms_mm,
        profile.bias_length_mm,
        profile.bias_depth_ratio,
        profile.bias_seed,
        profile.min_range_mm,
        profile.max_range_mm,
    )


@functools.lru_cache(maxsize=8)
def _field(rms_mm, length_mm, depth_ratio, seed, near_mm, far_mm) -> BiasField:
    rng = np.random.default_rng(seed)
    wave = rng.normal(0.0, 1.0 / length_mm, (MODES, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, MODES)
    weight = rng.normal(0.0, 1.0, (MODES, 3))
    lo = np.array([-HALF_WIDTH_MM, -HALF_WIDTH_MM, near_mm])
    hi = np.array([HALF_WIDTH_MM, HALF_WIDTH_MM, far_mm])
    volume = rng.uniform(lo, hi, (VOLUME_SAMPLES, 3))
    raw = BiasField(wave, phase, weight).at(volume)
    across = rms_mm / np.sqrt(2.0 + depth_ratio**2)
    target = np.array([across, across, depth_ratio * across])
    weight = weight * target / np.sqrt(np.mean(raw**2, axis=0))
    for array in (wave, phase, weight):
        array.setflags(write=False)
    return BiasField(wave, phase, weight)
