import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from navigation.geometry import make_transform, rotation_angle_between, translation_distance
from navigation.guidance import StaticWindow, mean_pose


def _pose(rotvec_deg, t_mm):
    return make_transform(Rotation.from_rotvec(rotvec_deg, degrees=True).as_matrix(), t_mm)


def _noisy(rng, base, mm=0.1, deg=0.05):
    return base @ _pose(rng.normal(0, deg, 3), rng.normal(0, mm, 3))


def test_mean_of_symmetric_pair_is_the_middle():
    a, b = _pose([0, 0, 10], [1, 0, 0]), _pose([0, 0, -10], [-1, 2, 0])
    mean = mean_pose([a, b])
    assert rotation_angle_between(mean, np.eye(4)) < 1e-12
    np.testing.assert_allclose(mean[:3, 3], [0, 1, 0], atol=1e-12)


def test_mean_pose_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"\(n, 4, 4\)"):
        mean_pose(np.zeros((3, 3)))


def test_noise_alone_never_restarts_and_the_mean_converges():
    rng = np.random.default_rng(0)
    base = _pose([5, -3, 20], [100, -50, 800])
    window = StaticWindow(500, 1.0, np.radians(0.5), probe_b_mm=[0, 0, 300])
    for _ in range(400):
        assert not window.add(_noisy(rng, base))
    assert window.restarts == 0
    mean = window.mean()
    assert translation_distance(mean, base) < 0.05
    assert np.degrees(rotation_angle_between(mean, base)) < 0.02


def test_a_moved_leg_restarts_the_window():
    rng = np.random.default_rng(1)
    base = _pose([0, 0, 0], [0, 0, 1000])
    window = StaticWindow(100, 1.0, np.radians(0.5), probe_b_mm=[0, 0, 300])
    for _ in range(50):
        window.add(_noisy(rng, base))
    moved = base @ _pose([0, 3, 0], [20, 0, 0])
    assert window.add(_noisy(rng, moved))
    assert len(window) == 1 and window.restarts == 1
    for _ in range(30):
        assert not window.add(_noisy(rng, moved))
    assert translation_distance(window.mean(), moved) < 0.1


def test_running_mean_matches_the_batch_mean_of_the_last_frames():
    rng = np.random.default_rng(2)
    base = _pose([1, 2, 3], [4, 5, 6])
    window = StaticWindow(20, 1.0, np.radians(0.5), probe_b_mm=[0, 0, 0])
    poses = [_noisy(rng, base, mm=0.05, deg=0.02) for _ in range(57)]
    for p in poses:
        window.add(p)
    batch = mean_pose(poses[-20:])
    assert len(window) == 20
    np.testing.assert_allclose(window.mean(), batch, atol=1e-9)
