"""The default joint model: converges, respects its speed limit, and can be stuck."""

from __future__ import annotations

import pytest

from hardware.emulator import FirstOrderJoints, JointModel, StuckJoints


def run(model, seconds, dt=0.002):
    for _ in range(round(seconds / dt)):
        model.advance(dt)


def test_reaches_target_exactly():
    model = FirstOrderJoints(time_constant_s=0.03)
    model.command((10.0, -20.0, 0.3, -0.1))
    run(model, 1.0)
    assert model.joints() == (10.0, -20.0, 0.3, -0.1)


def test_speed_limit():
    model = FirstOrderJoints(time_constant_s=0.001, max_speed=(50.0, 50.0, 1.0, 1.0))
    model.command((100.0, 0.0, 0.3, 0.0))
    run(model, 0.5)
    j1, _, j3, _ = model.joints()
    assert j1 == pytest.approx(25.0, abs=0.2)  # 0.5 s at 50 mm/s
    assert j3 == 0.3  # reached after 0.3 s at 1 rad/s


def test_stuck_joint_stays_put():
    model = StuckJoints(FirstOrderJoints(), [1])
    assert isinstance(model, JointModel)
    model.command((5.0, 5.0, 0.1, 0.1))
    run(model, 1.0)
    assert model.joints() == (5.0, 0.0, 0.1, 0.1)


def test_bad_parameters():
    with pytest.raises(ValueError, match="time_constant_s"):
        FirstOrderJoints(time_constant_s=0.0)
    with pytest.raises(ValueError, match=r"0\.\.3"):
        StuckJoints(FirstOrderJoints(), [4])
