"""The rendered stereo rig's static bias: per marker in the default scene, carried to the holes,
and per LED centre (what averaging frames cannot remove; docs/results.md, the closed loop).

``python -m sim.experiments.rig_bias`` prints both.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from models.scenario import load_scenario
from navigation.geometry import invert
from navigation.tracking import MarkerPose, StereoRig, track_frame
from sim.backends.stereo_tracker import MAX_RMS_MM, TOLERANCE_MM
from sim.cases import true_axes_xray
from sim.experiments import tracking
from sim.ir.render import IrStereoRenderer
from sim.scene import build_scene, names
from sim.scene.state import world_from_body
from sim.scene.tracker import world_from_tracker
from sim.xray.render import world_from_xray

RUN_MARKERS = ("bone", "carm", "robot")


def _mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_matrix([p[:3, :3] for p in poses]).mean().as_matrix()
    out[:3, 3] = np.mean([p[:3, 3] for p in poses], axis=0)
    return out


def _moved_mm(error: np.ndarray, points: dict[str, np.ndarray]) -> dict[str, float]:
    return {
        n: float(np.linalg.norm(error[:3, :3] @ x + error[:3, 3] - x)) for n, x in points.items()
    }


def marker_biases(frames: int = 20, seed: int = 0) -> dict:
    """Each run marker's mean tracked pose over ``frames`` rendered frames of the default scene
    against the truth: rotation (deg) and position (mm) bias, how far that error moves each
    hole centre (mm), and the hole's error in the bone frame from the bone and C-arm markers'
    biases together (the target's chain: bone <- tracker <- C-arm marker <- xray)."""
    scene = build_scene(load_scenario(seed=seed))
    data = scene.make_data()
    mujoco.mj_forward(scene.model, data)
    rng = np.random.default_rng(seed)
    tracker_from_world = invert(world_from_tracker(scene.scenario.tracker))
    rig = StereoRig.from_camera(scene.parts.stereo_camera)
    markers = {owner: scene.parts.markers[owner] for owner in RUN_MARKERS}
    tracked: dict[str, list[np.ndarray]] = {owner: [] for owner in markers}
    with IrStereoRenderer(scene) as ir:
        for k in range(frames):
            frame = ir.render(data, rng, timestamp_s=k / 20)
            poses = track_frame(
                frame.left,
                frame.right,
                rig,
                markers,
                timestamp_s=frame.timestamp_s,
                max_rms_mm=MAX_RMS_MM,
                tolerance_mm=TOLERANCE_MM,
            )
            for owner, pose in poses.items():
                if isinstance(pose, MarkerPose):
                    tracked[owner].append(pose.tracker_from_marker)
    tracker_from_xray = tracker_from_world @ world_from_xray(scene.model, data)
    holes = {
        name: tracker_from_xray[:3, :3] @ axis.point_mm + tracker_from_xray[:3, 3]
        for name, axis in true_axes_xray(scene, data).items()
    }
    out: dict = {}
    errors = {}
    for owner in markers:
        truth = tracker_from_world @ world_from_body(scene.model, data, names.marker_body(owner))
        mean = _mean_pose(tracked[owner])
        errors[owner] = mean @ invert(truth)
        turn = Rotation.from_matrix(errors[owner][:3, :3]).magnitude()
        out[owner] = {
            "frames": len(tracked[owner]),
            "rotation_bias_deg": float(np.degrees(turn)),
            "position_bias_mm": float(np.linalg.norm(mean[:3, 3] - truth[:3, 3])),
            "holes_moved_mm": _moved_mm(errors[owner], holes),
        }
    out["target_in_bone_frame_mm"] = _moved_mm(invert(errors["bone"]) @ errors["carm"], holes)
    return out


def led_centre_bias(poses: int = 10, renders: int = 8, seed: int = 0) -> dict:
    """Blob centres of the F marker against its LEDs' true projections (left camera, px) over
    ``poses`` poses of the tracking grid, each rendered ``renders`` times: the RMS of the
    per-LED mean (the bias) and of the per-LED spread (the noise)."""
    scene = build_scene(load_scenario(seed=seed))
    rng = np.random.default_rng(seed)
    data = tracking.clear_view(scene)
    world_from_tracker_mm = world_from_tracker(scene.scenario.tracker)
    marker = scene.parts.markers["plate"]
    K = StereoRig.from_camera(scene.parts.stereo_camera).K_left
    grid = tracking.grid_poses(rng)
    bias, noise = [], []
    with IrStereoRenderer(scene) as ir:
        for tracker_from_marker in grid[:: max(1, len(grid) // poses)][:poses]:
            tracking.place_marker(scene, data, world_from_tracker_mm @ tracker_from_marker)
            truth = invert(world_from_tracker_mm) @ world_from_body(
                scene.model, data, names.marker_body("plate")
            )
            errors = [
                tracking.centroid_errors(ir.render(data, rng).left, truth, marker, K)
                for _ in range(renders)
            ]
            if any(len(e) != 2 * len(marker.points_mm) for e in errors):
                continue  # an LED lost in a render: the pose tells nothing about the bias
            bias.extend(np.mean(errors, axis=0))
            noise.extend(np.std(errors, axis=0))
    return {
        "led_views": len(bias) // 2,
        "bias_rms_px": float(np.sqrt(np.mean(np.square(bias)))),
        "noise_rms_px": float(np.sqrt(np.mean(np.square(noise)))),
    }


if __name__ == "__main__":
    import json

    print(json.dumps({"markers": marker_biases(), "led_centres": led_centre_bias()}, indent=1))
