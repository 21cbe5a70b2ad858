"""Guidance: the controller that turns a shot and tracker frames into a laser on each hole axis.

It drives any backend of ``hardware.interface`` (the twin's or the bench's) and knows no other.
"""

from navigation.guidance.controller import (
    Cycle,
    GuidanceController,
    GuidanceSettings,
    State,
)
from navigation.guidance.pose_window import StaticWindow, mean_pose
from navigation.guidance.targets import HoleTarget, bone_marker_from_xray, targets_from_recovery

__all__ = [
    "Cycle",
    "GuidanceController",
    "GuidanceSettings",
    "HoleTarget",
    "State",
    "StaticWindow",
    "bone_marker_from_xray",
    "mean_pose",
    "targets_from_recovery",
]
