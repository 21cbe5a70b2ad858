"""Stereo calibration recovers the rig's exact intrinsics and baseline from rendered board views."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.scenario import load_scenario
from navigation.tracking.stereo_calibration import calibrate_stereo
from sim.scene import build_scene, names
from sim.scene.target import DEFAULT_BOARD, TARGET_GROUP
from sim.units import pos_quat_m, pose_mm

N_VIEWS = 12
SEED = 2
MARGIN_PX = 15.0
FACE_THE_RIG = Rotation.from_euler("x", 180.0, degrees=True)  # target +z toward the cameras


def _world_from_opencv_cam(model, data, name):
    cam = model.camera(name).id
    return pose_mm(data.cam_xpos[cam], data.cam_xmat[cam]) @ np.diag([1.0, -1.0, -1.0, 1.0])


def _board_poses(scene, data, rng, count):
    """``count`` world poses of the target 1.0-1.4 m in front of the rig, tilted 15-30 deg about
    x and y, whole in both images."""
    rig = scene.parts.stereo_camera
    k = rig.intrinsics()
    world_from_left = _world_from_opencv_cam(scene.model, data, names.TRACKER_LEFT)
    cams = [np.linalg.inv(_world_from_opencv_cam(scene.model, data, c)) for c in CAMERAS]
    w, h = DEFAULT_BOARD.plate_size_mm
    outline = np.array([[sx * w / 2, sy * h / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    poses = []
    while len(poses) < count:
        z = rng.uniform(1000.0, 1400.0)
        tracker_from_target = np.eye(4)
        tracker_from_target[:3, 3] = [
            rng.uniform(-0.3, 0.3) * z + 60.0,
            rng.uniform(-0.22, 0.22) * z,
            z,
        ]
        tilt = [rng.choice([-1, 1]) * rng.uniform(15.0, 30.0) for _ in range(2)]
        tilt = Rotation.from_euler("xyz", [*tilt, rng.uniform(-15.0, 15.0)], degrees=True)
        tracker_from_target[:3, :3] = (tilt * FACE_THE_RIG).as_matrix()
        world_from_target = world_from_left @ tracker_from_target
        inside = True
        for cam_from_world in cams:
            cam_from_target = cam_from_world @ world_from_target
            p = outline @ cam_from_target[:3, :3].T + cam_from_target[:3, 3]
            uv = (p @ k.T)[:, :2] / p[:, 2:]
            inside &= bool(
                np.all(uv >= MARGIN_PX)
                and np.all(uv[:, 0] <= rig.width_px - MARGIN_PX)
                and np.all(uv[:, 1] <= rig.height_px - MARGIN_PX)
            )
        if inside:
            poses.append(world_from_target)
    return poses


CAMERAS = (names.TRACKER_LEFT, names.TRACKER_RIGHT)


@pytest.fixture(scope="module")
def views():
    """Grey (left, right) images of the board alone (the rig is calibrated before the patient,
    robot and C-arm come in): only the target's geom group is drawn."""
    scene = build_scene(load_scenario())
    model, data = scene.model, scene.make_data()
    rig = scene.parts.stereo_camera
    target = model.body(names.TARGET).mocapid[0]
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[TARGET_GROUP] = 1
    left, right = [], []
    with mujoco.Renderer(model, height=rig.height_px, width=rig.width_px) as renderer:
        for pose in _board_poses(scene, data, np.random.default_rng(SEED), N_VIEWS):
            data.mocap_pos[target], data.mocap_quat[target] = pos_quat_m(pose)
            mujoco.mj_forward(model, data)
            for camera, images in zip(CAMERAS, (left, right), strict=True):
                renderer.update_scene(data, camera=camera, scene_option=option)
                images.append(cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2GRAY))
    return scene, left, right


def test_calibration_recovers_the_rig(views):
    scene, left, right = views
    rig = scene.parts.stereo_camera
    truth = rig.intrinsics()
    result = calibrate_stereo(
        left, right, DEFAULT_BOARD.inner_corners_mm(), DEFAULT_BOARD.pattern_size
    )
    assert result.n_views == N_VIEWS
    assert result.rms_px < 0.5
    for k in (result.K_left, result.K_right):
        np.testing.assert_allclose(np.diag(k)[:2], rig.focal_length_px, rtol=0.005)
        np.testing.assert_allclose(k[:2, 2], truth[:2, 2], atol=2.0)
    assert result.baseline_mm == pytest.approx(rig.baseline_mm, abs=0.5)
    angle = np.degrees(Rotation.from_matrix(result.right_from_left[:3, :3]).magnitude())
    assert angle < 0.1
    # the right camera sits at +baseline along the left camera's x
    assert result.right_from_left[0, 3] == pytest.approx(-rig.baseline_mm, abs=0.5)


def test_too_few_views_are_refused(views):
    _, left, right = views
    blank = np.zeros_like(left[0])
    with pytest.raises(ValueError, match="calibrate_stereo"):
        calibrate_stereo(
            [left[0], left[1], blank],
            [right[0], right[1], right[2]],
            DEFAULT_BOARD.inner_corners_mm(),
        )
