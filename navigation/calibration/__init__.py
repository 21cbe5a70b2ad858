"""C-arm calibration, the pure-math part (seed 000 section IV.C, eqs. 1-6).

Bead detection happens elsewhere; these modules take bead centres in the ``tracker`` frame (mm)
and their detected pixel centres. The camera is an OpenCV pinhole in the ``xray`` frame (X-ray
source at the origin, +z toward the detector, see docs/conventions.md) with the image-intensifier
distortion of `Distortion`. Millimetres, radians and pixels throughout.

- `blur`: the image chain's Gaussian blur, measured from the beads' edge profiles.
- `distortion`: the radial / spiral (S) / decentering distortion model and its inverse.
- `dlt`: Hartley-normalised direct linear transform (eqs. 3-4) and ``P = K [R | t]`` decomposition.
- `refine`: Levenberg-Marquardt refinement of intrinsics, distortion and ``xray_from_tracker``.
- `extrinsics`: the C-arm marker hand-eye step (eq. 5) and its use at each shot (eq. 6).
"""

from navigation.calibration.beads import BeadDetections, detect_beads
from navigation.calibration.blur import BeadBlur, BlurEstimate, measure_blur
from navigation.calibration.correspondence import PlateMatch, match_plate
from navigation.calibration.distortion import Distortion, undistortion_maps
from navigation.calibration.dlt import decompose_projection, dlt_projection
from navigation.calibration.extrinsics import (
    CarmMarkerCalibration,
    carm_marker_from_xray,
    tracker_from_xray_at_shot,
)
from navigation.calibration.refine import CarmCalibration, calibrate_carm, project

__all__ = [
    "BeadBlur",
    "BeadDetections",
    "BlurEstimate",
    "CarmCalibration",
    "CarmMarkerCalibration",
    "Distortion",
    "PlateMatch",
    "calibrate_carm",
    "carm_marker_from_xray",
    "decompose_projection",
    "detect_beads",
    "dlt_projection",
    "match_plate",
    "measure_blur",
    "project",
    "tracker_from_xray_at_shot",
    "undistortion_maps",
]
