import numpy as np
import pytest

from navigation.geometry import Axis
from navigation.kinematics import beam_residual


def test_residual_of_a_parallel_offset_beam():
    target = Axis([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    beam = Axis([3.0, -200.0, 4.0], [0.0, 1.0, 0.0])
    r = beam_residual(beam, target)
    assert r.angle_rad == pytest.approx(0.0, abs=1e-15)
    assert r.point_distance_mm == pytest.approx(5.0)
    assert r.line_distance_mm == pytest.approx(5.0)


def test_residual_of_a_tilted_beam_through_a_point_beside_the_target():
    target = Axis([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    beam = Axis([0.0, -100.0, 0.0], [np.sin(0.01), np.cos(0.01), 0.0])
    r = beam_residual(beam, target)
    assert r.angle_rad == pytest.approx(0.01)
    assert r.point_distance_mm == pytest.approx(100.0 * np.sin(0.01))
    assert r.line_distance_mm == pytest.approx(0.0, abs=1e-12)
    assert beam_residual(beam, target.reversed(), directed=True).angle_rad == pytest.approx(
        np.pi - 0.01
    )
