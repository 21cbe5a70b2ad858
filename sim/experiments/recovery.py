"""The recovery experiments (issue 5): a method over seeded one-shot cases, over the adversarial
set, and the two-shot method over pairs, each scored against the twin's truth.

The cases and their scoring are ``sim.cases``; ``distalnav experiment recovery|adversarial`` runs
these and writes their figures as JSON.
"""

from __future__ import annotations

import time

import numpy as np

from models.catalogue import load_part
from models.scenario import Scenario, parts
from sim.cases import (  # re-exported for tests/navigation until they import sim.cases
    ADVERSARIAL_KINDS,
    AdversarialCase,
    MethodScore,
    RecoveryCase,
    TwoShotCase,
    adversarial_cases,
    axis_errors,
    make_cases,
    make_two_shot_cases,
    no_distortion,
    score_method,
    true_axes_xray,
)
from sim.procedure.methods import as_shot, recoverer_for, two_shot_recoverer

__all__ = [
    "ADVERSARIAL_KINDS",
    "AdversarialCase",
    "RecoveryCase",
    "TwoShotCase",
    "adversarial_cases",
    "axis_errors",
    "make_cases",
    "make_two_shot_cases",
    "run_adversarial",
    "run_recovery_sweep",
    "run_two_shot_sweep",
    "score_method",
    "true_axes_xray",
]


def _case_recoverer(method: str, base: Scenario):
    """``recover(case) -> Recovery`` of ``method`` for the cases of ``base``: its nail design
    and its C-arm's exact ``K`` (every case's)."""
    recover = recoverer_for(
        method, parts(base).carm.intrinsics(), load_part("nails", base.nail.design)
    )
    return lambda case: recover(as_shot(case.image))


def _totals(scores: list[MethodScore], n: int) -> MethodScore:
    return MethodScore(
        np.concatenate([s.angle_deg for s in scores]),
        np.concatenate([s.position_mm for s in scores]),
        sum(s.refused for s in scores),
        n,
        (),
    )


def run_recovery_sweep(
    n: int,
    seed: int = 0,
    method: str = "model",
    carm_range_deg: float = 10.0,
    base: Scenario | None = None,
    batch: int = 25,
) -> dict:
    """``n`` seeded shots (C-arm within +-``carm_range_deg`` of lateral, Krettek deformations, the
    scenario's dose, no intensifier distortion) scored per hole against the truth.

    Returns the :meth:`MethodScore.summary` figures plus ``seconds_per_shot`` and the refusal
    reasons; rendered in batches of ``batch`` shots (seeds ``seed, seed + 1, ...``) to bound
    memory.
    """
    base = no_distortion(base)
    recover = _case_recoverer(method, base)
    scores, reasons, seconds = [], [], 0.0
    for k, start in enumerate(range(0, n, batch)):
        cases = make_cases(min(batch, n - start), seed + k, carm_range_deg, base)
        t0 = time.perf_counter()
        score = score_method(recover, cases)
        seconds += time.perf_counter() - t0
        scores.append(score)
        reasons.extend(score.reasons)
    total = _totals(scores, n)
    summary = total.summary()
    summary |= {"method": method, "seed": seed, "carm_range_deg": carm_range_deg}
    summary |= {"seconds_per_shot": seconds / n, "holes_scored": int(total.angle_deg.size)}
    summary["refusal_reasons"] = sorted(set(reasons))
    return summary


def run_adversarial(method: str = "model", seed: int = 0, per_kind: int = 6) -> dict:
    """Every :func:`~sim.cases.adversarial_cases` shot through ``method``: per kind, how many
    were refused and how many answers were false positives (an answer where there is no truth,
    or an axis past 1 deg or 1 mm)."""
    base = no_distortion(None)
    recover = _case_recoverer(method, base)
    rows: dict[str, dict] = {}
    for case in adversarial_cases(seed, per_kind, base):
        row = rows.setdefault(case.kind, {"shots": 0, "refused": 0, "false_positives": 0})
        row["shots"] += 1
        result = recover(case)
        if not result.ok:
            row["refused"] += 1
            continue
        if not case.truth_xray:
            row["false_positives"] += 1
            continue
        errors = [axis_errors(h.axis_xray, case.truth_xray[h.name]) for h in result.holes]
        row["false_positives"] += int(any(a > 1.0 or d > 1.0 for a, d in errors))
    total = {key: sum(r[key] for r in rows.values()) for key in ("shots", "refused")}
    total["false_positives"] = sum(r["false_positives"] for r in rows.values())
    return {"method": method, "seed": seed, "kinds": rows, **total}


def run_two_shot_sweep(
    n: int,
    seed: int = 0,
    second_angular_deg: float = 15.0,
    batch: int = 20,
    base: Scenario | None = None,
) -> dict:
    """:func:`~sim.cases.make_two_shot_cases` through the two-shot ``model`` method
    (:func:`~sim.procedure.methods.two_shot_recoverer`), scored per hole against the truth in
    the first shot's frame (the :meth:`MethodScore.summary` figures; ``shots`` is 2, the shots
    of a case)."""
    base = no_distortion(base)
    two_shots = two_shot_recoverer(
        parts(base).carm.intrinsics(), load_part("nails", base.nail.design)
    )

    def recover(pair: TwoShotCase):
        return two_shots(as_shot(pair.first.image), as_shot(pair.image2), pair.xray2_from_xray1)

    scores, reasons, seconds = [], [], 0.0
    for k, start in enumerate(range(0, n, batch)):
        pairs = make_two_shot_cases(min(batch, n - start), seed + k, 10.0, second_angular_deg, base)
        t0 = time.perf_counter()
        score = score_method(recover, pairs)
        seconds += time.perf_counter() - t0
        scores.append(score)
        reasons.extend(score.reasons)
    total = _totals(scores, n)
    summary = total.summary() | {"shots": 2, "second_angular_deg": second_angular_deg}
    summary |= {"seconds_per_pair": seconds / n, "refusal_reasons": sorted(set(reasons))}
    return summary
