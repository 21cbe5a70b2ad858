"""The tracker on rendered IR frames of the twin: poses against truth, and a hidden marker."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.scenario import load_scenario
from navigation.geometry import invert, rotation_angle_between, translation_distance
from navigation.tracking import MarkerPose, Missing, StereoRig, track_frame
from sim.experiments.tracking import measure_profiles
from sim.ir.render import IrStereoRenderer
from sim.scene import build_scene, names
from sim.scene.tracker import world_from_tracker
from sim.units import pose_mm

OWNERS = ("bone", "carm", "robot")


@pytest.fixture(scope="module")
def scene():
    return build_scene(load_scenario())


def _track(scene, data, seed=0):
    rig = StereoRig.from_camera(scene.parts.stereo_camera)
    with IrStereoRenderer(scene) as ir:
        frame = ir.render(data, np.random.default_rng(seed), timestamp_s=1.0)
    markers = {owner: scene.parts.markers[owner] for owner in OWNERS}
    return track_frame(frame.left, frame.right, rig, markers, timestamp_s=frame.timestamp_s)


def _truth(scene, data, owner):
    body = scene.model.body(names.marker_body(owner)).id
    world_from_marker = pose_mm(data.xpos[body], data.xmat[body])
    return invert(world_from_tracker(scene.scenario.tracker)) @ world_from_marker


def test_every_marker_of_the_default_scene_is_tracked_near_its_true_pose(scene):
    data = scene.make_data()
    result = _track(scene, data)
    for owner in OWNERS:
        pose = result[owner]
        assert isinstance(pose, MarkerPose), (owner, pose)
        truth = _truth(scene, data, owner)
        assert translation_distance(pose.tracker_from_marker, truth) < 1.5
        assert np.degrees(rotation_angle_between(pose.tracker_from_marker, truth)) < 1.5
        assert pose.timestamp_s == 1.0 and pose.rms_mm < 0.5


def test_a_marker_behind_the_leg_is_missing_with_a_reason(scene):
    data = scene.make_data()
    leg = scene.model.body(names.LEG).mocapid[0]
    turned = Rotation.from_euler("x", 180.0, degrees=True) * Rotation.from_quat(
        data.mocap_quat[leg], scalar_first=True
    )
    data.mocap_quat[leg] = turned.as_quat(scalar_first=True)  # the bone marker faces the table
    mujoco.mj_forward(scene.model, data)
    result = _track(scene, data)
    assert isinstance(result["bone"], Missing) and result["bone"].reason
    assert isinstance(result["carm"], MarkerPose) and isinstance(result["robot"], MarkerPose)


@pytest.mark.slow  # a statistical sweep: 36 rendered grid poses (~20 s), the figures of
# docs/results.md; the default suite checks the rendered rig on the default scene above
def test_both_profiles_stay_within_the_first_order_bound():
    figures = measure_profiles(seed=0)
    assert figures["tracking_rendered_missing"] <= figures["tracking_grid_poses"] // 4
    assert figures["tracking_rendered_position_over_bound"] <= 1.3
    assert (
        figures["tracking_pose_noise_position_rms_mm"]
        <= 2 * figures["tracking_pose_noise_profile_rms_mm"]
    )
