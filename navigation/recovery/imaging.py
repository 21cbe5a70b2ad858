"""What calibration tells every recovery about the C-arm: the imaging set-up of a shot.

Navigation knows the C-arm only through these figures, each measured by the C-arm calibration
(:mod:`navigation.calibration.procedure`) or read from a calibration file: never a value of
the twin.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from navigation.calibration.distortion import Distortion, undistortion_maps


@dataclass(frozen=True)
class ImagingSetup:
    """The calibrated C-arm.

    Attributes
    ----------
    K : ndarray, shape (3, 3)
        Intrinsics of the ``xray`` frame, px.
    distortion : Distortion or None
        The intensifier's distortion (None or all zero: the shots are undistorted).
    carm_marker_from_xray : ndarray, shape (4, 4)
        The fixed pose of the ``xray`` frame on the C-arm's marker, mm (seed 000's eq. 5).
    size_px : (int, int)
        The detector's (width, height), px.
    blur_sigma_px : float or None
        The detector's blur (focal spot and intensifier together) as calibration measured it
        from the plate's bead edges: the sigma of a Gaussian over point-sampled pixels, px.
        None: not measured (a method that needs it refuses).
    """

    K: np.ndarray
    distortion: Distortion | None
    carm_marker_from_xray: np.ndarray
    size_px: tuple[int, int]
    blur_sigma_px: float | None = None

    @classmethod
    def uncalibrated_pose(
        cls,
        K: np.ndarray,
        size_px: tuple[int, int],
        blur_sigma_px: float | None,
        distortion: Distortion | None = None,
    ) -> ImagingSetup:
        """A set-up for recovery alone (no tracked C-arm: ``carm_marker_from_xray`` identity)."""
        return cls(np.asarray(K, dtype=np.float64), distortion, np.eye(4), size_px, blur_sigma_px)


def undistorted(image: np.ndarray, K: np.ndarray, distortion: Distortion | None) -> np.ndarray:
    """The shot as float32 counts with the intensifier's distortion removed (bilinear, edge
    replicated), in the same pixel grid; unchanged when there is no distortion."""
    values = image.astype(np.float32)
    if distortion is None or not np.any(distortion.as_array()):
        return values
    h, w = image.shape
    map_x, map_y = undistortion_maps(K, distortion, (w, h))
    return cv2.remap(values, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
