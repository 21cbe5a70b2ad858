"""Optical tracking: blobs, stereo, marker identification and pose from stereo IR images."""

from navigation.tracking.blobs import detect_blobs
from navigation.tracking.camera_tracker import CameraTracker
from navigation.tracking.identify import Identified, identify_markers
from navigation.tracking.pose_fit import MarkerPose, TrackingError, fit_marker_pose
from navigation.tracking.rig import StereoRig
from navigation.tracking.stereo import (
    StereoCandidates,
    match_and_triangulate,
    stereo_candidates,
    triangulate,
)
from navigation.tracking.tracker import Missing, track_frame

__all__ = [
    "CameraTracker",
    "Identified",
    "MarkerPose",
    "Missing",
    "StereoCandidates",
    "StereoRig",
    "TrackingError",
    "detect_blobs",
    "fit_marker_pose",
    "identify_markers",
    "match_and_triangulate",
    "stereo_candidates",
    "track_frame",
    "triangulate",
]
