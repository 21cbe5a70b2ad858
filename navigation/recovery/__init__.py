"""Distal hole-axis recovery: one X-ray shot and its calibrated imaging set-up (plus the nail
design) in, each distal hole's axis in the ``xray`` frame with quality figures out, or a refusal
with its reason.

Every method is a :class:`Recoverer` built by name from :data:`METHODS` with
:func:`make_recoverer`; its thresholds are the scenario's ``[recovery.<method>]`` settings
(:mod:`models.recovery_settings`).
"""

from navigation.recovery.ellipse import Ellipse, fit_ellipse
from navigation.recovery.frontoparallel import FrontoparallelRecoverer
from navigation.recovery.imaging import ImagingSetup, undistorted
from navigation.recovery.model import ModelRecoverer
from navigation.recovery.positioning_aid import PositioningAid, positioning_aid, resolve_sign
from navigation.recovery.recoverer import PairRecoverer, Recoverer
from navigation.recovery.registry import (
    METHODS,
    TWO_SHOT_METHODS,
    make_recoverer,
    needs_tool_curve,
)
from navigation.recovery.result import HoleEstimate, Recovery, RecoveryRefused, check_shot
from navigation.recovery.toolcurve import HoleBlob, ToolCurve, ToolcurveRecoverer, hole_areas
from navigation.recovery.twoshot import TwoShotRecoverer, recover_two_shots

__all__ = [
    "METHODS",
    "TWO_SHOT_METHODS",
    "Ellipse",
    "FrontoparallelRecoverer",
    "HoleBlob",
    "HoleEstimate",
    "ImagingSetup",
    "ModelRecoverer",
    "PairRecoverer",
    "PositioningAid",
    "Recoverer",
    "Recovery",
    "RecoveryRefused",
    "ToolCurve",
    "ToolcurveRecoverer",
    "TwoShotRecoverer",
    "check_shot",
    "fit_ellipse",
    "hole_areas",
    "make_recoverer",
    "needs_tool_curve",
    "positioning_aid",
    "recover_two_shots",
    "resolve_sign",
    "undistorted",
]
