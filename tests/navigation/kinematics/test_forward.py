import numpy as np
import pytest

from navigation.geometry import check_transform, point_to_axis_distance
from navigation.kinematics import beam_axis, beam_direction, rcm_point_mm, robot_base_from_laser


def test_zero_joints_put_the_emitter_behind_the_rcm_beam_toward_the_patient(robot):
    pose = robot_base_from_laser(robot, [0.0, 0.0, 0.0, 0.0])
    rcm = np.asarray(robot.rcm_in_base_mm)
    np.testing.assert_allclose(pose[:3, 3], rcm - [0.0, robot.emitter_standoff_mm, 0.0])
    np.testing.assert_allclose(pose[:3, :3], [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15)


@pytest.mark.parametrize(
    ("q3_deg", "q4_deg", "expected"),
    [
        (30.0, 0.0, [0.0, np.cos(np.pi / 6), 0.5]),  # tilt about +x lifts the beam
        (0.0, 30.0, [-0.5, np.cos(np.pi / 6), 0.0]),  # arc about +z swings it toward -x
        (-30.0, -30.0, [0.5, 0.75, -np.sqrt(3) / 4]),
    ],
)
def test_beam_direction_analytic(q3_deg, q4_deg, expected):
    joints = [0.0, 0.0, np.radians(q3_deg), np.radians(q4_deg)]
    np.testing.assert_allclose(beam_direction(joints), expected, atol=1e-15)


def test_slides_move_the_rcm_along_base_x_and_z(robot):
    np.testing.assert_allclose(
        rcm_point_mm(robot, [12.0, -7.0, 0.3, 0.2]),
        np.asarray(robot.rcm_in_base_mm) + [12.0, 0.0, -7.0],
    )


def test_beam_passes_through_the_rcm_and_starts_at_the_standoff(robot, joint_samples):
    for q in joint_samples:
        beam = beam_axis(robot, q)
        rcm = rcm_point_mm(robot, q)
        assert point_to_axis_distance(rcm, beam) < 1e-10
        assert np.linalg.norm(rcm - beam.point_mm) == pytest.approx(robot.emitter_standoff_mm)
        np.testing.assert_allclose(beam.direction, beam_direction(q), atol=1e-15)
        check_transform(robot_base_from_laser(robot, q), atol=1e-12)


def test_malformed_joints_are_refused(robot):
    with pytest.raises(ValueError, match="joints"):
        robot_base_from_laser(robot, [0.0, 0.0, 0.0])
