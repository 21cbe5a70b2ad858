"""The scene puts the parts where the models say: robot limits, hole frames, cameras, C-arm."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models.nail import hole_frames
from models.scenario import load_scenario
from sim.scene import build_scene, names
from sim.scene.leg import world_from_femur
from sim.units import pose_mm


@pytest.fixture(scope="module")
def scene():
    return build_scene(load_scenario())


@pytest.fixture(scope="module")
def data(scene):
    return scene.make_data()


def test_robot_mjcf_limits_match_the_model(scene):
    limits = scene.parts.robot.joint_limits()
    for joint in names.ROBOT_JOINTS:
        short = joint.split("/")[1]
        lo, hi = limits[short]
        scale = 1e-3 if scene.parts.robot.is_prismatic(short) else 1.0  # mm -> m in the MJCF
        np.testing.assert_allclose(scene.model.joint(joint).range, [lo * scale, hi * scale])
        np.testing.assert_allclose(
            scene.model.actuator(names.servo(joint)).ctrlrange, [lo * scale, hi * scale]
        )
        assert scene.model.jnt_limited[scene.model.joint(joint).id]


def _site_pose(model, data, name):
    site = model.site(name).id
    return pose_mm(data.site_xpos[site], data.site_xmat[site])


def test_hole_sites_sit_at_the_true_hole_frames(scene, data):
    truth = hole_frames(scene.parts.nail, scene.scenario.nail.deformation)
    femur = world_from_femur(scene.scenario.leg)
    for hole, nail_from_hole in truth.items():
        np.testing.assert_allclose(
            _site_pose(scene.model, data, names.hole_site(hole)), femur @ nail_from_hole, atol=1e-6
        )


def _world_from_opencv_cam(model, data, name):
    cam = model.camera(name).id
    return pose_mm(data.cam_xpos[cam], data.cam_xmat[cam]) @ np.diag([1.0, -1.0, -1.0, 1.0])


def test_tracker_cameras_have_the_rig_intrinsics_and_baseline(scene, data):
    rig = scene.parts.stereo_camera
    for cam in (names.TRACKER_LEFT, names.TRACKER_RIGHT):
        c = scene.model.camera(cam).id
        np.testing.assert_array_equal(scene.model.cam_resolution[c], [rig.width_px, rig.height_px])
        np.testing.assert_allclose(
            scene.model.cam_intrinsic[c][:2], [rig.focal_length_mm / 1e3] * 2
        )
        np.testing.assert_allclose(
            scene.model.cam_sensorsize[c], np.array(rig.sensor_size_mm) / 1e3
        )
    left = _world_from_opencv_cam(scene.model, data, names.TRACKER_LEFT)
    right = _world_from_opencv_cam(scene.model, data, names.TRACKER_RIGHT)
    np.testing.assert_allclose(np.linalg.inv(right) @ left, rig.right_from_left(), atol=1e-6)


def test_every_tracked_marker_is_in_both_tracker_images(scene, data):
    rig = scene.parts.stereo_camera
    k = rig.intrinsics()
    for cam in (names.TRACKER_LEFT, names.TRACKER_RIGHT):
        cam_from_world = np.linalg.inv(_world_from_opencv_cam(scene.model, data, cam))
        for owner in ("bone", "carm", "robot"):
            for i in range(len(scene.parts.markers[owner].leds_mm)):
                led = data.geom_xpos[scene.model.geom(names.led_geom(owner, i)).id] * 1e3
                p = cam_from_world[:3, :3] @ led + cam_from_world[:3, 3]
                u, v = (k @ p)[:2] / p[2]
                assert 800.0 <= p[2] <= 1600.0, (cam, owner, i, p[2])
                assert 20 <= u <= rig.width_px - 20 and 20 <= v <= rig.height_px - 20, (cam, owner)


def _xray_pose(scene, angular_deg=0.0, orbital_deg=0.0):
    model = scene.model
    data = scene.make_data()
    data.qpos[model.joint(names.CARM_ANGULAR).qposadr[0]] = np.radians(angular_deg)
    data.qpos[model.joint(names.CARM_ORBITAL).qposadr[0]] = np.radians(orbital_deg)
    mujoco.mj_forward(model, data)
    return _world_from_opencv_cam(model, data, names.XRAY_CAMERA)


def test_xray_camera_is_the_source_and_looks_through_the_isocentre(scene):
    carm = scene.parts.carm
    iso = np.array(scene.scenario.carm.isocentre_mm)
    for angular, orbital in [(0.0, 0.0), (10.0, 0.0), (0.0, -12.0), (7.0, 9.0)]:
        world_from_xray = _xray_pose(scene, angular, orbital)
        source, beam = world_from_xray[:3, 3], world_from_xray[:3, 2]
        assert np.linalg.norm(source - iso) == pytest.approx(carm.source_to_isocentre_mm)
        assert np.linalg.norm(np.cross(beam, iso - source)) == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(_xray_pose(scene)[:3, 2], [0.0, -1.0, 0.0], atol=1e-12)


def test_carm_angular_tilts_the_beam_about_world_x_and_orbital_about_vertical(scene):
    beam = _xray_pose(scene, angular_deg=10.0)[:3, 2]
    assert beam[0] == pytest.approx(0.0, abs=1e-12)
    assert np.degrees(np.arctan2(beam[2], -beam[1])) == pytest.approx(-10.0)
    beam = _xray_pose(scene, orbital_deg=10.0)[:3, 2]
    assert beam[2] == pytest.approx(0.0, abs=1e-12)
    assert abs(np.degrees(np.arctan2(beam[0], -beam[1]))) == pytest.approx(10.0)


def test_xray_camera_intrinsics_match_the_carm_model(scene):
    carm = scene.parts.carm
    cam = scene.model.camera(names.XRAY_CAMERA).id
    np.testing.assert_array_equal(scene.model.cam_resolution[cam], [carm.image_size_px] * 2)
    np.testing.assert_allclose(
        scene.model.cam_intrinsic[cam][:2], [carm.source_to_image_mm / 1e3] * 2
    )
    np.testing.assert_allclose(scene.model.cam_sensorsize[cam], [carm.detector_width_mm / 1e3] * 2)


def test_no_geom_cuts_into_an_led(scene, data):
    """Every LED lens is whole: its carrier plate is tangent to it and no mount (the plate's
    post, a bone pin) passes through it, so no view hides part of a lens behind its own marker."""
    model = scene.model
    leds = np.flatnonzero(model.geom_group == names.LED_GROUP)
    others = np.flatnonzero(model.geom_group != names.LED_GROUP)
    others = [g for g in others if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
    fromto = np.zeros(6)
    assert len(leds) >= 16
    for led in leds:
        for other in others:
            gap_m = mujoco.mj_geomDistance(model, data, int(led), int(other), 0.01, fromto)
            assert gap_m > -1e-6, (model.geom(int(led)).name, model.geom(int(other)).name, gap_m)
