"""Guidance: the controller that turns a shot and tracker frames into a laser on each hole axis.

It drives any backend of ``hardware.interface`` (the twin's or the bench's) and knows no other.
"""

from navigation.guidance.controller import (
    Cycle,
    GuidanceController,
    GuidanceSettings,
    ImagingSetup,
    Recoverer,
    State,
)
from navigation.guidance.methods import METHODS, make_recoverer
from navigation.guidance.pose_window import StaticWindow, mean_pose
from navigation.guidance.targets import HoleTarget, bone_marker_from_xray, targets_from_recovery

__all__ = [
    "METHODS",
    "Cycle",
    "GuidanceController",
    "GuidanceSettings",
    "HoleTarget",
    "ImagingSetup",
    "Recoverer",
    "State",
    "StaticWindow",
    "bone_marker_from_xray",
    "make_recoverer",
    "mean_pose",
    "targets_from_recovery",
]
