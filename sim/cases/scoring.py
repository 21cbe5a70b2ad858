"""A recovery method's answers scored against the twin's truth: per-hole errors and refusals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navigation.geometry import Axis, angle_between, point_to_axis_distance


def axis_errors(estimate: Axis, truth: Axis) -> tuple[float, float]:
    """(angle in deg, distance in mm of the estimate from the true hole centre) of one axis."""
    angle = float(np.degrees(angle_between(estimate, truth)))
    return angle, float(point_to_axis_distance(truth.point_mm, estimate))


@dataclass(frozen=True)
class MethodScore:
    """A method over a set of cases: per-hole errors of its estimates and its refusals."""

    angle_deg: np.ndarray
    position_mm: np.ndarray
    refused: int
    cases: int
    reasons: tuple[str, ...]

    def false_positives(self, max_angle_deg: float = 1.0, max_position_mm: float = 1.0) -> int:
        """Estimates worse than the limits: each should have been a refusal."""
        bad = (self.angle_deg > max_angle_deg) | (self.position_mm > max_position_mm)
        return int(np.count_nonzero(bad))

    def summary(self) -> dict[str, float]:
        if len(self.angle_deg) == 0:
            return {"cases": self.cases, "refused": self.refused}
        return {
            "cases": self.cases,
            "refused": self.refused,
            "angle_mean_deg": float(self.angle_deg.mean()),
            "angle_p95_deg": float(np.percentile(self.angle_deg, 95)),
            "position_mean_mm": float(self.position_mm.mean()),
            "position_p95_mm": float(np.percentile(self.position_mm, 95)),
            "false_positives": self.false_positives(),
        }


def score_method(recover, cases: list) -> MethodScore:
    """Run ``recover(case) -> Recovery`` on every case and score its axes against the case's
    ``truth_xray`` (a :class:`~sim.cases.recovery.RecoveryCase` or a
    :class:`~sim.cases.two_shot.TwoShotCase`)."""
    angles, positions, reasons, refused = [], [], [], 0
    for case in cases:
        result = recover(case)
        if not result.ok:
            refused += 1
            reasons.append(result.reason or "")
            continue
        for hole in result.holes:
            angle, position = axis_errors(hole.axis_xray, case.truth_xray[hole.name])
            angles.append(angle)
            positions.append(position)
    return MethodScore(np.array(angles), np.array(positions), refused, len(cases), tuple(reasons))
