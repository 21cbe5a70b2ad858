"""Shots of the twin with their truth, for recovery tests and experiments, and their scoring.

``draws`` draws a case's nail deformation and C-arm rotation, ``truth`` reads the holes' true
axes in a shot's ``xray`` frame, ``recovery`` makes one-shot lateral cases, ``adversarial`` the
shots that must be refused, ``two_shot`` pairs of shots from two C-arm poses, and ``scoring``
scores a method's recoveries against the truth.  The truth is the twin's: navigation never sees
it.
"""

from sim.cases.adversarial import ADVERSARIAL_KINDS, AdversarialCase, adversarial_cases
from sim.cases.draws import KRETTEK, case_scenario, draw_deformation, no_distortion
from sim.cases.recovery import RecoveryCase, make_cases
from sim.cases.scoring import (
    CaseOutcome,
    MethodScore,
    axis_errors,
    is_false_positive,
    score_method,
)
from sim.cases.truth import true_axes_xray
from sim.cases.two_shot import TwoShotCase, make_two_shot_cases

__all__ = [
    "ADVERSARIAL_KINDS",
    "KRETTEK",
    "AdversarialCase",
    "CaseOutcome",
    "MethodScore",
    "RecoveryCase",
    "TwoShotCase",
    "adversarial_cases",
    "axis_errors",
    "case_scenario",
    "draw_deformation",
    "is_false_positive",
    "make_cases",
    "make_two_shot_cases",
    "no_distortion",
    "score_method",
    "true_axes_xray",
]
