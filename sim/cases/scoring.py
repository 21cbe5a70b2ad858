"""A recovery method's answers scored against the twin's truth: per-hole errors and refusals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from navigation.geometry import Axis, angle_between, point_to_axis_distance

FALSE_POSITIVE_DEG = 1.0  # a guided axis off by more (issue 5's rule) should have been refused
FALSE_POSITIVE_MM = 1.0


def is_false_positive(angle_deg: float, position_mm: float) -> bool:
    """Whether an answered axis off by ``angle_deg`` and ``position_mm`` is a false positive."""
    return angle_deg > FALSE_POSITIVE_DEG or position_mm > FALSE_POSITIVE_MM


def axis_errors(estimate: Axis, truth: Axis) -> tuple[float, float]:
    """(angle in deg, distance in mm of the estimate from the true hole centre) of one axis."""
    angle = float(np.degrees(angle_between(estimate, truth)))
    return angle, float(point_to_axis_distance(truth.point_mm, estimate))


@dataclass(frozen=True)
class CaseOutcome:
    """One case's answer: the refusal's reason, or each guided hole's (angle deg, position mm)
    and the method's own quality figures of it."""

    reason: str | None
    holes: dict[str, tuple[float, float]]
    quality: dict[str, dict[str, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class MethodScore:
    """A method over a set of cases: per-hole errors of its estimates and its refusals."""

    angle_deg: np.ndarray
    position_mm: np.ndarray
    refused: int
    cases: int
    reasons: tuple[str, ...]
    outcomes: tuple[CaseOutcome, ...] = ()  # one per case, in the cases' order

    def false_positives(
        self, max_angle_deg: float = FALSE_POSITIVE_DEG, max_position_mm: float = FALSE_POSITIVE_MM
    ) -> int:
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
    outcomes = []
    for case in cases:
        result = recover(case)
        if not result.ok:
            outcomes.append(CaseOutcome(result.reason or "", {}))
            continue
        errors = {h.name: axis_errors(h.axis_xray, case.truth_xray[h.name]) for h in result.holes}
        outcomes.append(CaseOutcome(None, errors, {h.name: dict(h.quality) for h in result.holes}))
    errors = [e for o in outcomes for e in o.holes.values()]
    reasons = tuple(o.reason for o in outcomes if o.reason is not None)
    return MethodScore(
        np.array([a for a, _ in errors]),
        np.array([d for _, d in errors]),
        len(reasons),
        len(cases),
        reasons,
        tuple(outcomes),
    )
