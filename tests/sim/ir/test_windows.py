"""Supersampled LED windows: the same pixels as a whole frame rendered finer, at a fraction of the
cost, and LED discs whose centroids sit on the projected LED centres."""

from __future__ import annotations

import copy
from dataclasses import replace

import cv2
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.scenario import load_scenario, parts
from sim.experiments import tracking
from sim.ir import IrStereoRenderer
from sim.ir.render import FLAGS_OFF
from sim.ir.windows import Frustum, LedWindows
from sim.scene import build_scene, names
from sim.scene.tracker import world_from_tracker
from sim.units import pose_mm

SUPERSAMPLE = 4


@pytest.fixture(scope="module")
def scene():
    return build_scene(load_scenario())


@pytest.fixture(scope="module")
def renderer(scene):
    with IrStereoRenderer(scene, supersample=SUPERSAMPLE) as r:
        yield r


@pytest.fixture(scope="module")
def half_scene():
    """The default scene seen by cameras of half the resolution (same field of view): the
    whole-frame reference below costs a quarter."""
    scenario = load_scenario()
    full = parts(scenario)
    camera = full.stereo_camera
    half = replace(
        camera,
        width_px=camera.width_px // 2,
        height_px=camera.height_px // 2,
        pixel_size_um=2 * camera.pixel_size_um,
    )
    return build_scene(scenario, replace(full, stereo_camera=half))


@pytest.fixture(scope="module")
def half_renderer(half_scene):
    with IrStereoRenderer(half_scene, supersample=SUPERSAMPLE) as r:
        yield r


@pytest.fixture(scope="module")
def fine(half_renderer):
    """Whole frames of ``half_renderer``'s cameras rendered SUPERSAMPLE times finer and
    area-averaged to their pixels."""
    renderer = half_renderer
    model = copy.deepcopy(renderer.model)
    model.vis.global_.offwidth = renderer.width * SUPERSAMPLE
    model.vis.global_.offheight = renderer.height * SUPERSAMPLE
    big = mujoco.Renderer(
        model, height=renderer.height * SUPERSAMPLE, width=renderer.width * SUPERSAMPLE
    )
    for flag, value in FLAGS_OFF.items():
        big.scene.flags[flag] = value

    def render(data, camera):
        big.update_scene(data, camera=camera, scene_option=renderer._option)
        image = big.render().max(axis=2).astype(np.float32) / 255.0
        size = (renderer.width, renderer.height)
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA).astype(np.float64)

    yield render
    big.close()


def _rolled_leg(scene, roll_deg):
    data = scene.make_data()
    leg = scene.model.body(names.LEG).mocapid[0]
    roll = Rotation.from_rotvec([np.radians(roll_deg), 0.0, 0.0])  # about the femur axis
    turned = roll * Rotation.from_quat(data.mocap_quat[leg], scalar_first=True)
    data.mocap_quat[leg] = turned.as_quat(scalar_first=True)
    mujoco.mj_forward(scene.model, data)
    return data


def test_cut_spans_the_pixel_edges():
    whole = Frustum(left=-0.012, right=0.012, bottom=-0.009, top=0.009, near=0.03)
    assert whole.cut((0, 1024), (0, 768), (1024, 768)) == pytest.approx(whole)
    a = whole.cut((0, 300), (100, 110), (1024, 768))
    b = whole.cut((300, 1024), (100, 110), (1024, 768))
    assert a.right == pytest.approx(b.left)
    assert a.right == pytest.approx(-0.012 + 0.024 * 300 / 1024)
    assert a.top == pytest.approx(0.009 - 0.018 * 100 / 768)  # row 0 is the top
    assert a.top - a.bottom == pytest.approx(0.018 * 10 / 768)


def test_supersample_below_two_is_refused(renderer):
    with pytest.raises(ValueError, match="supersample"):
        LedWindows(renderer.model, np.array([0]), 1, renderer._option, {})


@pytest.mark.parametrize("roll_deg", [0.0, 100.0, 120.0, 180.0])
def test_windows_are_the_finely_rendered_frame(half_scene, half_renderer, fine, roll_deg):
    """Leg rolled so that the thigh hides the bone marker in part or whole: the windows keep
    every geom that may hide an LED, so each pixel is what the whole fine frame gives, but for
    a few edge samples that the window's own projection rounds the other way (each fine pixel
    holds 1/16 of a pixel's area)."""
    data = _rolled_leg(half_scene, roll_deg)
    for camera in (names.TRACKER_LEFT, names.TRACKER_RIGHT):
        expected = fine(data, camera)
        assert expected.max() > 0.9  # LEDs in view
        difference = np.abs(half_renderer.radiance(data, camera) - expected)
        assert difference.max() <= 1 / SUPERSAMPLE**2, camera
        assert np.count_nonzero(difference > 1e-6) <= 4, camera


@pytest.mark.parametrize("from_edge_px", [0.3, -1.4])
def test_a_window_cut_by_the_image_edge_is_pasted_in_part(
    half_scene, half_renderer, fine, from_edge_px
):
    """The F marker placed so that its LED 0 projects onto the left or right image edge (that
    far inside it)."""
    scene, renderer = half_scene, half_renderer
    data = tracking.clear_view(scene)
    u_px = from_edge_px if from_edge_px > 0 else renderer.width + from_edge_px
    k = scene.parts.stereo_camera.intrinsics()
    depth_mm = 1200.0
    tracker_from_marker = np.eye(4)
    tracker_from_marker[:3, 3] = [(u_px - k[0, 2]) * depth_mm / k[0, 0], 0.0, depth_mm]
    tracker_from_marker[:3, :3] = np.diag([1.0, -1.0, -1.0])  # LEDs face the cameras
    tracking.place_marker(
        scene, data, world_from_tracker(scene.scenario.tracker) @ tracker_from_marker
    )
    expected = fine(data, names.TRACKER_LEFT)
    edge = expected[:, :3] if u_px < 1 else expected[:, -3:]
    assert edge.max() > 0.1  # part of LED 0's disc is in the image
    difference = np.abs(renderer.radiance(data, names.TRACKER_LEFT) - expected)
    assert difference.max() <= 1 / SUPERSAMPLE**2


def _led_centres(scene, data, camera):
    """(N, 2) projections (u, v) of the tracked LED geoms' centres in ``camera``, px."""
    cam = scene.model.camera(camera).id
    world_from_cam = pose_mm(data.cam_xpos[cam], data.cam_xmat[cam]) @ np.diag([1, -1, -1, 1.0])
    cam_from_world = np.linalg.inv(world_from_cam)
    k = scene.parts.stereo_camera.intrinsics()
    out = []
    for owner in ("bone", "carm", "robot"):
        for i in range(len(scene.parts.markers[owner].leds_mm)):
            led = data.geom_xpos[scene.model.geom(names.led_geom(owner, i)).id] * 1000.0
            p = cam_from_world[:3, :3] @ led + cam_from_world[:3, 3]
            out.append((k @ p)[:2] / p[2])
    return np.array(out)


def _centroid_errors(radiance, centres, half=6):
    """(N, 2) radiance-weighted centroid of a (2 half + 1) px square around each centre, minus
    the centre, px."""
    errors = []
    for u, v in centres:
        c, r = round(u), round(v)
        patch = radiance[r - half : r + half + 1, c - half : c + half + 1]
        rows, cols = np.mgrid[r - half : r + half + 1, c - half : c + half + 1]
        errors.append(
            [(patch * cols).sum() / patch.sum() - u, (patch * rows).sum() / patch.sum() - v]
        )
    return np.array(errors)


def test_led_discs_are_centred_on_the_leds(scene, renderer):
    """The rasteriser's few coverage samples move a 5 px disc's centroid by hundredths of a pixel
    (what biased the rig's poses); the supersampled windows leave a few thousandths."""
    data = scene.make_data()
    with IrStereoRenderer(scene, supersample=1) as coarse:
        for camera in (names.TRACKER_LEFT, names.TRACKER_RIGHT):
            centres = _led_centres(scene, data, camera)
            fine_rms = np.sqrt(
                np.mean(_centroid_errors(renderer.radiance(data, camera), centres) ** 2)
            )
            coarse_rms = np.sqrt(
                np.mean(_centroid_errors(coarse.radiance(data, camera), centres) ** 2)
            )
            assert fine_rms < 0.01, camera
            assert coarse_rms > 2 * fine_rms, camera
