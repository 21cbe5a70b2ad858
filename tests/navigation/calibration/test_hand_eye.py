"""Robot registration by hand-eye calibration on synthetic poses with known X and Z."""

from __future__ import annotations

import numpy as np
import pytest

from models import catalogue
from navigation.calibration.hand_eye import (
    HandEyeError,
    calibrate_hand_eye,
    calibrate_robot_marker,
    nominal_robot_marker_from_robot_base,
)
from navigation.geometry import (
    angle_between,
    from_rotvec,
    invert,
    rotation_angle_between,
    translation_distance,
)
from navigation.kinematics import beam_axis, robot_base_from_laser

ROBOT = catalogue.load_part("robots", "bartlab_4dof")
X_TRUE = from_rotvec(np.radians([1.2, -0.8, 1.5]), [-122.0, -118.0, -13.0])  # marker_from_base
Z_TRUE = from_rotvec([-0.49, 0.0, 0.0], [-22.0, -30.0, -100.0])  # laser_from_ee_marker
TRACKER_FROM_ROBOT_MARKER = from_rotvec([2.6, 0.2, 0.1], [50.0, -150.0, 1500.0])


def _joints(n: int, seed: int = 0) -> np.ndarray:
    lo, hi = np.array(list(ROBOT.joint_limits().values())).T
    return np.random.default_rng(seed).uniform(0.8 * lo, 0.8 * hi, size=(n, 4))


def _poses(joints, rng=None, sigma_mm=0.0, sigma_rad=0.0):
    """Both markers' tracked poses at each joint vector, noise applied in the marker frames."""

    def noisy(pose):
        if rng is None:
            return pose
        return pose @ from_rotvec(rng.normal(0, sigma_rad, 3), rng.normal(0, sigma_mm, 3))

    t_rm = [noisy(TRACKER_FROM_ROBOT_MARKER) for _ in joints]
    t_ee = [
        noisy(TRACKER_FROM_ROBOT_MARKER @ X_TRUE @ robot_base_from_laser(ROBOT, q) @ Z_TRUE)
        for q in joints
    ]
    return np.array(t_rm), np.array(t_ee)


def test_exact_poses_give_both_unknowns():
    joints = _joints(8)
    result = calibrate_robot_marker(ROBOT, joints, *_poses(joints))
    assert translation_distance(result.robot_marker_from_robot_base, X_TRUE) < 1e-8
    assert rotation_angle_between(result.robot_marker_from_robot_base, X_TRUE) < 1e-10
    assert translation_distance(result.laser_from_ee_marker, Z_TRUE) < 1e-8
    assert result.rms_translation_mm < 1e-8 and result.n_poses == 8
    assert result.method == "shah+lsq"


def test_noisy_poses_refined_stay_near_the_truth():
    joints = _joints(12, seed=1)
    rng = np.random.default_rng(2)
    poses = _poses(joints, rng, sigma_mm=0.02, sigma_rad=np.radians(0.01))
    result = calibrate_robot_marker(ROBOT, joints, *poses)
    assert translation_distance(result.robot_marker_from_robot_base, X_TRUE) < 1.0
    assert np.degrees(rotation_angle_between(result.robot_marker_from_robot_base, X_TRUE)) < 0.05
    assert 0.0 < result.rms_translation_mm < 0.3


def test_the_beam_in_the_marker_frame_follows_from_x():
    joints = _joints(6, seed=3)
    result = calibrate_robot_marker(ROBOT, joints, *_poses(joints))
    q = (10.0, -20.0, 0.2, -0.1)
    expected = beam_axis(ROBOT, q).transformed(X_TRUE)
    beam = result.beam_in_robot_marker(ROBOT, q)
    assert angle_between(beam, expected, directed=True) < 1e-10
    np.testing.assert_allclose(beam.point_mm, expected.point_mm, atol=1e-8)
    np.testing.assert_allclose(result.robot_base_from_robot_marker, invert(X_TRUE), atol=1e-8)


def test_the_nominal_mounting_is_the_design_origin_with_base_axes():
    nominal = invert(nominal_robot_marker_from_robot_base(ROBOT))
    np.testing.assert_allclose(nominal[:3, :3], np.eye(3))
    np.testing.assert_allclose(nominal[:3, 3], ROBOT.marker_in_base_mm)


def test_too_few_poses_are_refused():
    joints = _joints(2)
    with pytest.raises(HandEyeError, match="at least 3 poses"):
        calibrate_robot_marker(ROBOT, joints, *_poses(joints))


def test_poses_turning_about_one_axis_only_are_refused():
    joints = _joints(6)
    joints[:, 3] = 0.0  # tilt only: every rotation about base x
    with pytest.raises(HandEyeError, match="fewer than two axes"):
        calibrate_robot_marker(ROBOT, joints, *_poses(joints))


def test_a_marker_that_moved_during_the_run_is_refused():
    joints = _joints(10)
    t_rm, t_ee = _poses(joints)
    t_ee[5:] = t_ee[5:] @ from_rotvec([0.0, 0.0, 0.0], [8.0, 0.0, 0.0])  # bracket knocked
    with pytest.raises(HandEyeError, match="residuals too large"):
        calibrate_robot_marker(ROBOT, joints, t_rm, t_ee)


def test_mismatched_inputs_are_value_errors():
    joints = _joints(5)
    t_rm, t_ee = _poses(joints)
    with pytest.raises(ValueError, match="tracker_from_ee_marker has 4 poses"):
        calibrate_hand_eye(t_rm, t_ee[:4], [robot_base_from_laser(ROBOT, q) for q in joints])
    with pytest.raises(ValueError, match=r"joints: expected shape \(N, 4\)"):
        calibrate_robot_marker(ROBOT, joints[:, :3], t_rm, t_ee)
