"""The tracker against the twin's truth: both profiles over a grid of marker poses, and the bound.

A marker (the plate's F marker: the plate is a free mocap body, so the marker can be put
anywhere) is placed at a grid of poses across the working volume, facing the rig within a few
tens of degrees.  The rendered profile sees it through the IR stereo renderer and
``navigation.tracking.track_frame``; the pose-noise profile through ``PoseNoiseTrackerSim`` and
the same pose fit.  Beside each profile's RMS errors stands the first-order depth bound of one
stereo point, ``z^2 sigma_disparity / (f b)``, with ``sigma_disparity`` measured from the same
frames (detected blob centres against the true LED projections).
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from models.scenario import load_scenario
from navigation.geometry import apply_points, invert, rotation_angle_between
from navigation.tracking import MarkerPose, StereoRig, detect_blobs, fit_marker_pose, track_frame
from sim.backends.pose_noise_tracker import PoseNoiseTrackerSim
from sim.ir.render import IrStereoRenderer
from sim.procedure.carm_calibration import calibration_data
from sim.scene import Scene, build_scene, names
from sim.scene.state import place_mocap, world_from_body
from sim.scene.tracker import world_from_tracker

DISTANCES_MM = (800.0, 950.0, 1100.0, 1250.0, 1400.0, 1500.0)
LATERAL_MM = (-150.0, 0.0, 150.0)


def grid_poses(rng: np.random.Generator, tilt_deg: float = 30.0) -> list[np.ndarray]:
    """``tracker_from_marker`` poses: LEDs toward the rig, tilted up to ``tilt_deg``."""
    poses = []
    facing = Rotation.from_euler("x", 180.0, degrees=True)  # marker +z toward the camera (-z)
    for z in DISTANCES_MM:
        for x in LATERAL_MM:
            for y in LATERAL_MM[::2]:
                tilt = Rotation.from_euler(
                    "xyz",
                    [*rng.uniform(-tilt_deg, tilt_deg, 2), rng.uniform(-180, 180)],
                    degrees=True,
                )
                pose = np.eye(4)
                pose[:3, :3] = (facing * tilt).as_matrix()
                pose[:3, 3] = [x, y, z]
                poses.append(pose)
    return poses


def clear_view(scene: Scene) -> mujoco.MjData:
    """Leg out of the beam and the C-arm slid away, so that the grid measures the tracker alone."""
    data = calibration_data(scene)
    data.qpos[scene.model.joint(names.CARM_SLIDE).qposadr[0]] = scene.model.joint(
        names.CARM_SLIDE
    ).range[1]
    mujoco.mj_forward(scene.model, data)
    return data


def place_marker(scene: Scene, data: mujoco.MjData, world_from_marker: np.ndarray) -> None:
    """The F marker (on the calibration plate's mocap body) at ``world_from_marker`` (4, 4),
    mm, forward kinematics done."""
    plate_from_marker = scene.parts.plate.plate_from_marker()
    place_mocap(scene.model, data, names.PLATE, world_from_marker @ invert(plate_from_marker))
    mujoco.mj_forward(scene.model, data)


def measure_profiles(seed: int = 0) -> dict:
    """RMS position (mm) and rotation (deg) errors of both profiles and the bound, over the grid."""
    scene = build_scene(load_scenario(seed=seed))
    rng = np.random.default_rng(seed)
    data = clear_view(scene)
    world_from_tracker_mm = world_from_tracker(scene.scenario.tracker)
    marker = scene.parts.markers["plate"]
    camera = scene.parts.stereo_camera
    rig = StereoRig.from_camera(camera)
    noise_tracker = PoseNoiseTrackerSim(
        scene.model, scene.parts.pose_tracker, world_from_tracker_mm, rng
    )
    rendered, noisy, depth, centroid_err, missing = [], [], [], [], 0
    with IrStereoRenderer(scene) as ir:
        for i, tracker_from_marker in enumerate(grid_poses(rng)):
            place_marker(scene, data, world_from_tracker_mm @ tracker_from_marker)
            truth = invert(world_from_tracker_mm) @ world_from_body(
                scene.model, data, names.marker_body("plate")
            )
            frame = ir.render(data, rng, timestamp_s=float(i))
            result = track_frame(
                frame.left,
                frame.right,
                rig,
                {"F": marker},
                timestamp_s=frame.timestamp_s,
                max_rms_mm=2.0,
                tolerance_mm=3.5,
            )["F"]
            leds = noise_tracker.measure_leds_mm(data, "plate")
            noisy.append(_errors(fit_marker_pose(marker.points_mm, leds, timestamp_s=0.0), truth))
            centroid_err.extend(centroid_errors(frame.left, truth, marker, rig.K_left))
            depth.append(truth[2, 3])
            if isinstance(result, MarkerPose):
                rendered.append(_errors(result, truth))
            else:
                missing += 1
    sigma_centre = float(np.sqrt(np.mean(np.square(centroid_err))))
    sigma_disparity = np.sqrt(2.0) * sigma_centre
    bound = np.square(depth) * sigma_disparity / (camera.focal_length_px * camera.baseline_mm)
    rendered, noisy = np.array(rendered), np.array(noisy)
    return {
        "tracking_grid_poses": len(depth),
        "tracking_rendered_missing": missing,
        "tracking_rendered_position_rms_mm": _rms(rendered[:, 0]),
        "tracking_rendered_rotation_rms_deg": _rms(rendered[:, 1]),
        "tracking_pose_noise_position_rms_mm": _rms(noisy[:, 0]),
        "tracking_pose_noise_rotation_rms_deg": _rms(noisy[:, 1]),
        "tracking_centroid_sigma_px": sigma_centre,
        "tracking_depth_bound_rms_mm": _rms(bound),
        "tracking_rendered_position_over_bound": _rms(rendered[:, 0]) / _rms(bound),
        "tracking_pose_noise_profile_rms_mm": scene.parts.pose_tracker.position_rms_mm,
    }


def _errors(pose: MarkerPose, truth: np.ndarray) -> tuple[float, float]:
    position = float(np.linalg.norm(pose.tracker_from_marker[:3, 3] - truth[:3, 3]))
    angle = float(np.degrees(rotation_angle_between(pose.tracker_from_marker, truth)))
    return position, angle


def centroid_errors(image, tracker_from_marker, marker, k) -> list[float]:
    """Per-coordinate errors (px) of the blobs detected in ``image`` (the left camera's)
    against the true projections by ``k`` (3, 3) of ``marker``'s LEDs at
    ``tracker_from_marker`` (4, 4, mm; the tracker frame is the left camera's); LEDs with no
    blob within 1 px are left out."""
    leds = apply_points(tracker_from_marker, marker.points_mm)
    uvw = leds @ k.T
    truth = uvw[:, :2] / uvw[:, 2:]
    blobs = detect_blobs(image)
    if len(blobs) == 0:
        return []
    distance = np.linalg.norm(truth[:, None] - blobs[None], axis=2)
    nearest = distance.argmin(axis=1)
    close = distance[np.arange(len(truth)), nearest] < 1.0
    return list((blobs[nearest[close]] - truth[close]).ravel())


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")
