"""Seed 000's C-arm calibration from tracked shots of the bead plate.

For each plate pose: detect the beads, identify them from the plate's asymmetry, and place them in
the tracker frame through the plate's tracked marker.  All poses together give one set of 3-D to
2-D correspondences for one C-arm pose; DLT then Levenberg-Marquardt recover ``K``, the
distortion and ``tracker_from_xray``, and eq. 5 turns that into ``carm_marker_from_xray`` through
the tracked C-arm marker.  A pose whose beads cannot be detected or matched is skipped with its
reason; too few points in all is a refusal, never a silent bad calibration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from models.calibration_plate import CalibrationPlate
from navigation.calibration.beads import detect_beads
from navigation.calibration.blur import BlurEstimate, measure_blur
from navigation.calibration.correspondence import match_plate
from navigation.calibration.distortion import undistortion_maps
from navigation.calibration.extrinsics import CarmMarkerCalibration, carm_marker_from_xray
from navigation.calibration.refine import CarmCalibration, calibrate_carm, project
from navigation.geometry import apply_points, invert

MIN_POINTS = 60
MAX_RMS_PX = 1.0
OUTLIER_PX = 1.0
REFINEMENTS = 1
# An image intensifier's distortion is radial (pincushion) and spiral (S); decentering terms would
# only trade off against the principal point.
FIXED_DISTORTION = ("p1", "p2")
# The blur from the beads' edge profiles (`measure_blur`): a few beads a shot (10-30 ms each)
# agree to ~0.005 px; fewer than MIN_BLUR_BEADS measured in all is a refusal.
BLUR_BEADS_PER_SHOT = 4
MIN_BLUR_BEADS = 8


class CalibrationError(ValueError):
    """The shots cannot give a calibration; the message says why."""


@dataclass(frozen=True)
class PlateShot:
    """One X-ray shot of the plate and the tracker's poses at exposure (mm)."""

    image: np.ndarray
    tracker_from_plate_marker: np.ndarray
    tracker_from_carm_marker: np.ndarray


@dataclass(frozen=True)
class PoseReport:
    """What one plate pose contributed: points used and their RMS residual, or why none."""

    index: int
    n_points: int
    rms_px: float
    skipped_reason: str | None = None


@dataclass(frozen=True)
class CarmCalibrationResult:
    """The calibration, eq. 5's marker calibration, what each pose gave, the beads rejected as
    outliers, and the image chain's blur measured from the beads (`measure_blur`)."""

    calibration: CarmCalibration
    carm_marker: CarmMarkerCalibration
    poses: tuple[PoseReport, ...]
    n_rejected: int = 0
    blur: BlurEstimate = field(kw_only=True)

    @property
    def n_points(self) -> int:
        return self.calibration.n_points

    @property
    def blur_sigma_px(self) -> float:
        """The measured Gaussian blur sigma, px (`BlurEstimate.sigma_px`)."""
        return self.blur.sigma_px


def beads_in_tracker(shot: PlateShot, plate: CalibrationPlate, bead_index: np.ndarray):
    """(M, 3) the given beads' centres in the tracker frame, mm."""
    tracker_from_plate = shot.tracker_from_plate_marker @ invert(plate.plate_from_marker())
    return apply_points(tracker_from_plate, plate.bead_centres_mm()[bead_index])


def calibrate_from_plate_shots(
    shots: list[PlateShot],
    plate: CalibrationPlate,
    *,
    min_points: int = MIN_POINTS,
    refinements: int = REFINEMENTS,
) -> CarmCalibrationResult:
    """Calibrate the C-arm from tracked plate shots taken at one C-arm pose.

    After the first calibration, each refinement re-detects the beads in the shots with the
    estimated distortion removed, where a bead's image is symmetric again, maps the centres back
    through the estimated distortion and calibrates once more: centroids of distorted blobs are
    biased outward by a few hundredths of a pixel, enough to bias the source's depth.

    The blur is measured on the raw shots with the first detections (an undistorted image is an
    interpolated one, blurred by the interpolation); a calibration whose blur cannot be measured
    is refused with the reason.
    """
    images = [shot.image for shot in shots]
    *correspondences, raw_detections = _correspondences(shots, images, plate, min_points)
    calibration, inliers = _fit_with_outlier_rejection(*correspondences[:2])
    for _ in range(refinements):
        cal = calibration
        maps = undistortion_maps(cal.K, cal.distortion, images[0].shape[::-1])
        undistorted = [_remap(image, maps) for image in images]
        correspondences = _correspondences(shots, undistorted, plate, min_points)[:4]
        points, ideal_px, owners, skipped = correspondences
        pixels = _redistort(ideal_px, cal.K, cal.distortion)
        calibration, inliers = _fit_with_outlier_rejection(points, pixels)
    points, _, owners, skipped = correspondences
    if calibration.reprojection_rms_px > MAX_RMS_PX:
        raise CalibrationError(
            f"reprojection RMS {calibration.reprojection_rms_px:.2f} px exceeds {MAX_RMS_PX} px"
        )
    blur = _blur(images, raw_detections)
    owners = owners[inliers]
    markers = np.array([shots[i].tracker_from_carm_marker for i in sorted(set(owners))])
    return CarmCalibrationResult(
        calibration=calibration,
        carm_marker=carm_marker_from_xray(markers, calibration.tracker_from_xray),
        poses=_pose_reports(len(shots), owners, calibration, skipped),
        n_rejected=int(np.count_nonzero(~inliers)),
        blur=blur,
    )


def _blur(images, detections) -> BlurEstimate:
    """The blur from the shots whose beads were matched to the plate, or a refusal."""
    used = [i for i, found in enumerate(detections) if found is not None]
    try:
        return measure_blur(
            [images[i] for i in used],
            [detections[i] for i in used],
            max_beads_per_image=BLUR_BEADS_PER_SHOT,
            min_beads=MIN_BLUR_BEADS,
        )
    except ValueError as exc:
        raise CalibrationError(f"the blur cannot be measured: {exc}") from exc


def _correspondences(shots, images, plate: CalibrationPlate, min_points: int):
    """Bead centres in the tracker frame, their pixels, the pose each came from, skipped poses,
    and each shot's detections (None for a skipped one)."""
    points, pixels, owners, skipped = [], [], [], {}
    detections = [None] * len(shots)
    for i, (shot, image) in enumerate(zip(shots, images, strict=True)):
        try:
            found = detect_beads(image)
            match = match_plate(found, plate)
        except ValueError as exc:
            skipped[i] = str(exc)
            continue
        detections[i] = found
        points.append(beads_in_tracker(shot, plate, match.bead_index))
        pixels.append(match.centres_px)
        owners.append(np.full(len(match.bead_index), i))
    n_found = sum(len(p) for p in points)
    if n_found < min_points:
        reasons = "; ".join(f"pose {i}: {why}" for i, why in skipped.items())
        raise CalibrationError(
            f"too few beads: {n_found} in {len(points)} of {len(shots)} poses, need {min_points}"
            + (f" ({reasons})" if reasons else "")
        )
    stacked = np.concatenate(points), np.concatenate(pixels), np.concatenate(owners)
    return *stacked, skipped, detections


def _remap(image: np.ndarray, maps) -> np.ndarray:
    """The image resampled through ``maps``, edges replicated (no artificial dark border)."""
    return cv2.remap(image, *maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _redistort(ideal_px: np.ndarray, K: np.ndarray, distortion) -> np.ndarray:
    """Pixels of an undistorted image (same ``K``) back to the distorted image."""
    xy = (ideal_px - K[:2, 2]) / np.diag(K)[:2]
    return distortion.distort(xy) * np.diag(K)[:2] + K[:2, 2]


def _fit_with_outlier_rejection(points: np.ndarray, pixels: np.ndarray):
    """A robust fit, then a least-squares refit without the beads it cannot explain.

    A bead is an outlier when its residual exceeds ``OUTLIER_PX`` and five robust sigmas (a bead
    half under the table's edge, say, whose centroid the background pulls).
    """
    first = calibrate_carm(points, pixels, loss="soft_l1", fixed_distortion=FIXED_DISTORTION)
    residual = np.linalg.norm(first.residuals_px, axis=1)
    sigma = 1.4826 * np.median(residual)
    inliers = residual <= max(OUTLIER_PX, 5.0 * sigma)
    second = calibrate_carm(points[inliers], pixels[inliers], fixed_distortion=FIXED_DISTORTION)
    return second, inliers


def _pose_reports(n_shots, owners, calibration: CarmCalibration, skipped) -> tuple[PoseReport, ...]:
    residual = np.linalg.norm(calibration.residuals_px, axis=1)
    reports = []
    for i in range(n_shots):
        mine = residual[owners == i]
        if i in skipped:
            reports.append(PoseReport(i, 0, float("nan"), skipped[i]))
        else:
            reports.append(PoseReport(i, len(mine), float(np.sqrt(np.mean(mine**2)))))
    return tuple(reports)


def reproject(result: CarmCalibrationResult, points_tracker_mm: np.ndarray) -> np.ndarray:
    """(N, 2) pixels where the calibrated C-arm shows tracker-frame points."""
    xray = apply_points(result.calibration.xray_from_tracker, points_tracker_mm)
    return project(xray, result.calibration.K, result.calibration.distortion)
