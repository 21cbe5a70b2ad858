"""The navigation FK of the laser against MuJoCo's ``robot/laser`` site, on random joint samples."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models.scenario import load_scenario
from navigation.geometry import invert
from navigation.kinematics import robot_base_from_laser
from sim.scene import build_scene, names
from sim.scene.robot import world_from_robot_base
from sim.units import m_from_mm, pose_mm


@pytest.fixture(scope="module")
def scene():
    return build_scene(load_scenario())


def _set_joints(model, data, joints) -> None:
    j1, j2, j3, j4 = joints
    for name, value in zip(names.ROBOT_JOINTS, (m_from_mm(j1), m_from_mm(j2), j3, j4), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)


def test_fk_matches_the_laser_site_to_a_nanometre(scene):
    model, data = scene.model, scene.make_data()
    robot = scene.parts.robot
    base_from_world = invert(world_from_robot_base(scene.scenario.robot))
    lo, hi = np.array(list(robot.joint_limits().values())).T
    site = model.site(names.LASER_SITE).id
    worst_mm, worst_beam, worst_frame = 0.0, 0.0, 0.0
    for q in np.random.default_rng(3).uniform(lo, hi, size=(100, 4)):
        _set_joints(model, data, q)
        truth = base_from_world @ pose_mm(data.site_xpos[site], data.site_xmat[site])
        fk = robot_base_from_laser(robot, q)
        worst_mm = max(worst_mm, float(np.linalg.norm(fk[:3, 3] - truth[:3, 3])))
        worst_beam = max(worst_beam, float(np.linalg.norm(fk[:3, 2] - truth[:3, 2])))
        worst_frame = max(worst_frame, float(np.abs(fk[:3, :3] - truth[:3, :3]).max()))
    assert worst_mm < 1e-6
    assert worst_beam < 1e-9  # +z, the beam
    assert worst_frame < 1e-9  # x and y too: the whole laser frame
