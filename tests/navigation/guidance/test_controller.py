"""The guidance controller against exact fake devices: aims where the chain of frames says, and
turns the laser off in the cycle a condition fails."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models import catalogue
from navigation.geometry import Axis, angle_between, invert, make_transform, point_to_axis_distance
from navigation.guidance import GuidanceController, GuidanceSettings, State
from navigation.kinematics import beam_axis, inverse_kinematics
from navigation.recovery import HoleEstimate, ImagingSetup, Recoverer, Recovery

from .fakes import fake_devices

ROBOT = catalogue.load_part("robots", "bartlab_4dof")
PERIOD_S = 1 / 60
SETTINGS = GuidanceSettings(imaging_frames=5, aim_frames=5)


def _pose(rotvec_deg, t_mm):
    return make_transform(Rotation.from_rotvec(rotvec_deg, degrees=True).as_matrix(), t_mm)


TRACKER_FROM_ROBOT = _pose([90, 10, 0], [100, 300, 1500])
ROBOT_MARKER_FROM_BASE = _pose([2, -1, 1], [-120, -120, -10])
TRACKER_FROM_BONE = _pose([-80, 5, 20], [150, 700, 1300])
TRACKER_FROM_CARM = _pose([0, 90, 0], [-300, 500, 1400])
CARM_FROM_XRAY = _pose([0, 0, 180], [0, 100, -900])


def _world(goal_base: Axis):
    """Devices and the recovery that put ``goal_base`` (robot_base) in front of the controller."""
    tracker_from_base = TRACKER_FROM_ROBOT @ ROBOT_MARKER_FROM_BASE
    axis_tracker = goal_base.transformed(tracker_from_base)
    axis_xray = axis_tracker.transformed(invert(TRACKER_FROM_CARM @ CARM_FROM_XRAY))
    poses = {"robot": TRACKER_FROM_ROBOT, "bone": TRACKER_FROM_BONE, "carm": TRACKER_FROM_CARM}
    devices = fake_devices(poses)
    imaging = ImagingSetup(np.eye(3), None, CARM_FROM_XRAY, (8, 8))
    hole = HoleEstimate("distal_1", axis_xray, {})
    recoverer = _Answer(Recovery("model", "ok", (hole,)))
    assert isinstance(recoverer, Recoverer)
    controller = GuidanceController(
        devices, ROBOT, ROBOT_MARKER_FROM_BASE, imaging, recoverer, SETTINGS
    )
    return devices, controller


class _Answer:
    """A recoverer that gives one answer, whatever the shot."""

    method = "model"

    def __init__(self, answer: Recovery) -> None:
        self.answer = answer
        self.calls = 0

    def recover(self, image, imaging) -> Recovery:
        self.calls += 1
        return self.answer


def _run(devices, controller, cycles: int):
    for _ in range(cycles):
        controller.step()
        devices.clock.t += PERIOD_S


GOAL = Axis([15.0, 600.0, 320.0], [0.05, 1.0, -0.04])


def test_aims_the_beam_on_the_hole_and_lights_the_laser():
    devices, controller = _world(GOAL)
    _run(devices, controller, 20)
    assert controller.state is State.AIMED
    assert devices.robot.laser_on
    beam = beam_axis(ROBOT, devices.robot.joints)
    assert angle_between(beam, GOAL) < 1e-9
    assert point_to_axis_distance(GOAL.point_mm, beam) < 1e-6
    np.testing.assert_allclose(devices.robot.target, inverse_kinematics(ROBOT, GOAL), atol=1e-9)


def test_sensor_hit_is_drill_aligned_and_next_hole_finishes():
    devices, controller = _world(GOAL)
    _run(devices, controller, 20)
    devices.sensor.hit = True
    _run(devices, controller, 1)
    assert controller.state is State.DRILL_ALIGNED
    controller.next_hole()
    assert controller.state is State.DONE and not devices.robot.laser_on


@pytest.mark.parametrize(
    ("breakage", "reason"),
    [
        (lambda d: d.tracker.hidden.add("bone"), "bone marker not tracked"),
        (lambda d: d.tracker.hidden.add("robot"), "robot marker not tracked"),
        (lambda d: setattr(d.tracker, "delay_s", 0.15), "ms old"),
        (lambda d: setattr(d.robot, "fault", "estop"), "robot fault estop"),
    ],
)
def test_laser_goes_off_in_the_cycle_guidance_fails(breakage, reason):
    devices, controller = _world(GOAL)
    _run(devices, controller, 20)
    assert devices.robot.laser_on
    breakage(devices)
    cycle = controller.step()
    assert not devices.robot.laser_on and not cycle.laser_on
    assert controller.state is State.LOST
    assert reason in controller.reason


def test_a_stale_frame_just_inside_the_limit_keeps_guiding():
    devices, controller = _world(GOAL)
    _run(devices, controller, 20)
    devices.tracker.delay_s = 0.09
    _run(devices, controller, 2)
    assert devices.robot.laser_on and controller.state is State.AIMED


def test_guidance_recovers_when_the_marker_returns():
    devices, controller = _world(GOAL)
    _run(devices, controller, 20)
    devices.tracker.hidden.add("bone")
    _run(devices, controller, 3)
    devices.tracker.hidden.clear()
    _run(devices, controller, 10)
    assert controller.state is State.AIMED and devices.robot.laser_on


def test_an_unreachable_hole_is_refused_naming_the_joint_and_never_lit():
    steep = Axis([15.0, 600.0, 320.0], [0.0, 1.0, 1.0])  # 45 deg tilt > the 30 deg limit
    devices, controller = _world(steep)
    _run(devices, controller, 20)
    assert controller.state is State.REFUSED
    assert "j3_tilt" in controller.reason
    assert not any(on for _, on in devices.robot.laser_history)


def test_a_refused_recovery_refuses_guidance():
    devices, controller = _world(GOAL)
    controller.recoverer = _Answer(Recovery.refused("model", "the shot is blank: no contrast"))
    _run(devices, controller, 10)
    assert controller.state is State.REFUSED
    assert "blank" in controller.reason
    assert devices.imager.n_shots == 1 and not devices.robot.laser_on


class _Pair(_Answer):
    """A two-view recoverer: the one-shot answer is never asked for; the pair's is."""

    def recover_pair(self, image, imaging, image2, imaging2, xray2_from_xray1) -> Recovery:
        self.pair_args = (image, image2, xray2_from_xray1)
        return self.answer

    def recover(self, image, imaging) -> Recovery:
        raise AssertionError("two-shot guidance asked for a one-shot recovery")


def test_two_shots_ask_for_a_second_view_and_recover_both_with_their_relative_pose():
    devices, controller = _world(GOAL)
    pair = _Pair(controller.recoverer.answer)
    controller = GuidanceController(
        devices,
        ROBOT,
        ROBOT_MARKER_FROM_BASE,
        controller.imaging,
        pair,
        GuidanceSettings(imaging_frames=5, aim_frames=5, shots=2, second_view_deg=15.0),
    )
    _run(devices, controller, 6)
    assert controller.state is State.REPOSITION and controller.turn_request_deg == (15.0, 0.0)
    assert devices.imager.n_shots == 1 and not devices.robot.laser_on
    turn = _pose([15, 0, 0], [0, 0, 0])  # the C-arm turned about its marker's x
    devices.tracker.poses["carm"] = TRACKER_FROM_CARM @ turn
    controller.resume_imaging()
    _run(devices, controller, 20)
    assert devices.imager.n_shots == 2
    _, _, xray2_from_xray1 = pair.pair_args
    expected = invert(CARM_FROM_XRAY) @ invert(turn) @ CARM_FROM_XRAY
    np.testing.assert_allclose(xray2_from_xray1, expected, atol=1e-9)
    # the targets are in the first view's frame: the laser goes where the one-shot run aims
    assert controller.state is State.AIMED
    assert angle_between(beam_axis(ROBOT, devices.robot.joints), GOAL) < 1e-9


def test_two_shots_need_a_method_with_a_two_view_mode():
    devices, controller = _world(GOAL)
    with pytest.raises(ValueError, match="no two-shot recovery"):
        GuidanceController(
            devices,
            ROBOT,
            ROBOT_MARKER_FROM_BASE,
            controller.imaging,
            controller.recoverer,
            GuidanceSettings(shots=2),
        )
    with pytest.raises(ValueError, match="shots must be 1 or 2"):
        GuidanceSettings(shots=3)
