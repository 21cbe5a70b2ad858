"""The imaging set-up the recovery tests hand the methods: a shot's intrinsics, the detector
size, and the blur as the C-arm calibration measures it on the same twin."""

from __future__ import annotations

import numpy as np

from navigation.recovery import ImagingSetup

SIZE_PX = (1024, 1024)


def imaging(K: np.ndarray, blur_px: float | None = None) -> ImagingSetup:
    """An undistorted 1024 px shot's set-up with intrinsics ``K`` and blur ``blur_px``."""
    return ImagingSetup.uncalibrated_pose(K, SIZE_PX, blur_px)
