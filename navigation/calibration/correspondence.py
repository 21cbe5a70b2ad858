"""Which plate bead is which detection: the plate-to-image homography from its large beads.

The large beads (on our plate, row and column, (0, 0), (0, 1), (2, 2), (3, 2) and (4, 4)) break
every symmetry of the grid, the mirror of a view from the plate's back included. The detections are
split by diameter into small and large; every injective assignment of the detected large beads (3 or
more) to the plate's large beads is a hypothesis. Its first transform is the exact one through the
large beads (a homography from 4, an affine map from 3; both may mirror), which predicts all beads;
a bead is matched to the detection of its size class nearest its prediction within 0.3 of the local
pitch in pixels, the homography is refitted to all matches (``cv2.findHomography``) and the matching
repeated until it settles. The hypothesis with the most matches, then the lowest residual, wins; a
runner-up with a different labelling as good as the winner makes the view ambiguous. With 5 or more
large beads, an assignment whose least-squares homography leaves the large beads an RMS residual
above ``max_residual_px * sqrt(n_beads / n_large)`` is not tried: a labelling that matches every
large detection so cannot pass the residual check (its RMS over at most ``n_beads`` beads would
exceed ``max_residual_px``). On the default plate's shots this takes a shot from 0.31 to 0.12 s on
this machine, with the same answer. A large blob that is no bead (the exhaustive search found no
labelling around one either) is refused. The image-intensifier distortion is not modelled here: the
homography's residual includes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from models.calibration_plate import CalibrationPlate
from navigation.calibration.beads import BeadDetections

GATE_PITCH_FRACTION = 0.3  # a detection matches a prediction within this fraction of the pitch
MIN_SIZE_RATIO = 1.2  # the large/small diameter gap must be at least this ratio
MAX_ITERATIONS = 5


@dataclass(frozen=True)
class PlateMatch:
    """Detections identified as plate beads.

    ``bead_index``: (M,) indices into ``plate.bead_centres_mm()``, ascending; ``centres_px``:
    (M, 2) the matched detections' (u, v) centres; ``homography``: (3, 3) from plate (x, y) in mm
    to pixels; ``residual_px``: RMS distance of the matched centres from the homography's
    predictions.
    """

    bead_index: np.ndarray
    centres_px: np.ndarray
    homography: np.ndarray
    residual_px: float


@dataclass(frozen=True)
class _Hypothesis:
    detection_of_bead: dict[int, int]
    homography: np.ndarray
    residual_px: float


def _apply(homography: np.ndarray, xy: np.ndarray) -> np.ndarray:
    h = np.column_stack([xy, np.ones(len(xy))]) @ homography.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return h[:, :2] / h[:, 2:3]  # inf / nan behind the camera: the caller rejects those


def _rms(homography: np.ndarray, src: np.ndarray, dst: np.ndarray) -> float:
    """RMS distance (px) of ``dst`` (N, 2) from ``homography`` applied to ``src`` (N, 2)."""
    predicted = _apply(homography, np.asarray(src, dtype=np.float64))
    return float(np.sqrt(np.mean(np.sum((predicted - dst) ** 2, axis=1))))


def _split_by_size(diameters_px: np.ndarray) -> np.ndarray:
    """Boolean mask of the large detections: above the widest gap in log diameter."""
    if len(diameters_px) < 2:
        return np.zeros(len(diameters_px), dtype=bool)
    order = np.sort(np.log(diameters_px))
    gaps = np.diff(order)
    widest = int(np.argmax(gaps))
    if gaps[widest] < np.log(MIN_SIZE_RATIO):
        return np.zeros(len(diameters_px), dtype=bool)
    return np.log(diameters_px) > order[widest]


def _match(
    predicted: np.ndarray,
    gate_px: np.ndarray,
    centres_px: np.ndarray,
    bead_large: np.ndarray,
    det_large: np.ndarray,
) -> dict[int, int]:
    """One-to-one bead -> detection within the gate and of the same size class."""
    distance = np.linalg.norm(predicted[:, None, :] - centres_px[None, :, :], axis=2)
    allowed = (distance <= gate_px[:, None]) & (bead_large[:, None] == det_large[None, :])
    if not allowed.any():
        return {}
    cost = np.where(allowed, distance, 1e6)
    beads, dets = linear_sum_assignment(cost)
    return {int(b): int(d) for b, d in zip(beads, dets, strict=True) if allowed[b, d]}


def _gates(homography: np.ndarray, grid_xy: np.ndarray, pitch_mm: float) -> np.ndarray:
    """Per bead: the gate in pixels, a fraction of the shorter local pitch."""
    at = _apply(homography, grid_xy)
    along_x = np.linalg.norm(_apply(homography, grid_xy + [pitch_mm, 0.0]) - at, axis=1)
    along_y = np.linalg.norm(_apply(homography, grid_xy + [0.0, pitch_mm]) - at, axis=1)
    return GATE_PITCH_FRACTION * np.minimum(along_x, along_y)


def _refine(
    initial: np.ndarray,
    grid_xy: np.ndarray,
    pitch_mm: float,
    detections: BeadDetections,
    bead_large: np.ndarray,
    det_large: np.ndarray,
) -> _Hypothesis | None:
    homography = initial
    matched: dict[int, int] = {}
    for _ in range(MAX_ITERATIONS):
        if not np.all(np.isfinite(homography)):
            return None
        predicted = _apply(homography, grid_xy)
        if not np.all(np.isfinite(predicted)):
            return None
        gate = _gates(homography, grid_xy, pitch_mm)
        new = _match(predicted, gate, detections.centres_px, bead_large, det_large)
        if len(new) < 4:
            return None
        beads = np.array(sorted(new))
        src = grid_xy[beads].astype(np.float64)
        dst = detections.centres_px[[new[b] for b in beads]].astype(np.float64)
        fitted, _ = cv2.findHomography(src, dst, 0)
        if fitted is None:
            return None
        homography = fitted
        if new == matched:
            break
        matched = new
    beads = np.array(sorted(matched))
    if len(beads) < 4:
        return None
    dst = detections.centres_px[[matched[b] for b in beads]]
    return _Hypothesis(matched, homography, _rms(homography, grid_xy[beads], dst))


def match_plate(
    detections: BeadDetections,
    plate: CalibrationPlate,
    *,
    min_matches: int = 12,
    max_residual_px: float = 4.0,
) -> PlateMatch:
    """Identify detected beads as plate beads; see the module docstring for the method.

    Raises ``ValueError`` when fewer than 3 large beads are found (or more than the plate has),
    when fewer than ``min_matches`` beads match, when the homography's RMS residual exceeds
    ``max_residual_px``, or when two different labellings explain the detections equally well.
    """
    grid_xy = plate.bead_centres_mm()[:, :2]
    diameters = plate.bead_diameters_mm()
    bead_large = diameters > plate.bead_diameter_mm
    plate_large = np.flatnonzero(bead_large)
    if len(detections) < 3:
        raise ValueError(f"match_plate: only {len(detections)} beads detected")
    det_large = _split_by_size(np.asarray(detections.diameters_px, dtype=float))
    large = np.flatnonzero(det_large)
    if len(large) < 3:
        raise ValueError(
            f"match_plate: found {len(large)} large beads, need at least 3 of the plate's "
            f"{len(plate_large)} to fix its orientation"
        )
    if len(large) > len(plate_large):
        raise ValueError(
            f"match_plate: found {len(large)} large beads, the plate has only {len(plate_large)}"
        )
    max_large_rms_px = max_residual_px * np.sqrt(len(grid_xy) / len(large))
    hypotheses = _hypotheses(detections, plate, large, det_large, max_large_rms_px)
    if not hypotheses:
        raise ValueError("match_plate: no assignment of the large beads fits the grid")
    hypotheses.sort(key=lambda h: (-len(h.detection_of_bead), h.residual_px))
    best = hypotheses[0]
    count = len(best.detection_of_bead)
    if count < min_matches:
        raise ValueError(f"match_plate: only {count} beads matched, need {min_matches}")
    if best.residual_px > max_residual_px:
        raise ValueError(
            f"match_plate: homography residual {best.residual_px:.2f} px exceeds "
            f"{max_residual_px:.2f} px"
        )
    for other in hypotheses[1:]:
        if other.detection_of_bead == best.detection_of_bead:
            continue
        if len(other.detection_of_bead) >= count and other.residual_px <= max_residual_px:
            raise ValueError(
                f"match_plate: ambiguous view: two labellings match {count} beads each"
            )
        break
    beads = np.array(sorted(best.detection_of_bead), dtype=np.int64)
    centres = detections.centres_px[[best.detection_of_bead[b] for b in beads]].copy()
    return PlateMatch(beads, centres, best.homography, best.residual_px)


def _hypotheses(
    detections: BeadDetections,
    plate: CalibrationPlate,
    large: np.ndarray,
    det_large: np.ndarray,
    max_large_rms_px: float,
) -> list[_Hypothesis]:
    """The refined hypothesis of every assignment of the ``large`` detections to the plate's
    large beads, but those whose least-squares fit (5 or more) leaves the large beads an RMS
    residual above ``max_large_rms_px``."""
    grid_xy = plate.bead_centres_mm()[:, :2]
    bead_large = plate.bead_diameters_mm() > plate.bead_diameter_mm
    src_all = detections.centres_px[large].astype(np.float32)
    hypotheses = []
    for chosen in permutations(np.flatnonzero(bead_large), len(large)):
        src = grid_xy[list(chosen)].astype(np.float32)
        if len(large) == 3:
            affine = cv2.getAffineTransform(src, src_all)
            initial = np.vstack([affine, [0.0, 0.0, 1.0]])
        elif len(large) == 4:
            initial = cv2.getPerspectiveTransform(src, src_all)
        else:
            initial, _ = cv2.findHomography(src, src_all, 0)
            if initial is None or _rms(initial, src, src_all) > max_large_rms_px:
                continue
        if initial is None or abs(np.linalg.det(initial[:2, :2])) < 1e-12:
            continue
        found = _refine(initial, grid_xy, plate.pitch_mm, detections, bead_large, det_large)
        if found is not None:
            hypotheses.append(found)
    return hypotheses
