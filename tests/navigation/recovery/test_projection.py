"""The nail-piece ray lengths against ``models.raycast`` and their pose derivatives against
central differences; the piece fit's Levenberg-Marquardt on a noise-free synthetic ROI."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.raycast import cylinder_interval, difference_length
from navigation.recovery.piecefit import PieceModel, Roi, extra_names, fit_piece, moved
from navigation.recovery.projection import piece_lengths

K = np.array([[4452.0, 0.0, 514.5], [0.0, 4452.0, 509.5], [0.0, 0.0, 1.0]])
R_NAIL, HALF, R_HOLE = 5.5, 20.0, 2.6


def _pose() -> np.ndarray:
    pose = np.eye(4)
    nominal = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).T
    pose[:3, :3] = Rotation.from_rotvec([0.1, -0.15, 0.05]).as_matrix() @ nominal
    pose[:3, 3] = [3.0, -2.0, 620.0]
    return pose


def _rays(u0=440, u1=620, v0=400, v1=600) -> np.ndarray:
    uu, vv = np.meshgrid(np.arange(u0, u1), np.arange(v0, v1))
    rays = np.linalg.solve(K, np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)]))
    return np.ascontiguousarray((rays / np.linalg.norm(rays, axis=0)).T)


def test_lengths_agree_with_the_renderer_core():
    pose, dirs = _pose(), _rays()
    R, p = pose[:3, :3], pose[:3, 3]
    o = np.broadcast_to(-(R.T @ p), dirs.shape)
    d = dirs @ R
    axis_x = [1, 2, 0]  # cylinder_interval's axis is z: give it (y, z, x)
    n_near, n_far = cylinder_interval(o[:, axis_x], d[:, axis_x], R_NAIL, HALF)
    h_near, h_far = cylinder_interval(o, d, R_HOLE, 2 * R_NAIL)
    expected = difference_length(n_near[None], n_far[None], h_near[None], h_far[None])
    lengths = piece_lengths(dirs, pose, R_NAIL, HALF, R_HOLE, tunnel_half_mm=2 * R_NAIL)
    assert np.count_nonzero(expected) > 5000 and np.count_nonzero(expected == 0) > 1000
    np.testing.assert_allclose(lengths.material, expected, atol=1e-9)
    # the hole within the nail and the tunnel (the hole's cylinder capped at 11 mm)
    whole = cylinder_interval(o[:, axis_x], d[:, axis_x], R_NAIL, HALF)
    nail_chord = np.maximum(whole[1] - whole[0], 0.0)
    np.testing.assert_allclose(lengths.hole, nail_chord - expected, atol=1e-9)
    np.testing.assert_allclose(lengths.tunnel, np.maximum(h_far - h_near, 0.0), atol=1e-9)


def _all(dirs, pose, canal=6.0, tunnel=9.0):
    lengths = piece_lengths(dirs, pose, R_NAIL, HALF, R_HOLE, False, canal, tunnel)
    return np.stack([lengths.material, lengths.hole, lengths.canal, lengths.tunnel], axis=1)


def test_derivatives_match_central_differences():
    pose, dirs = _pose(), _rays()
    jac = piece_lengths(dirs, pose, R_NAIL, HALF, R_HOLE, True, 6.0, 9.0).jacobian
    eps = 1e-6
    columns = []
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps
        columns.append((_all(dirs, moved(pose, e)) - _all(dirs, moved(pose, -e))) / (2 * eps))
    canal = (_all(dirs, pose, 6.0 + eps) - _all(dirs, pose, 6.0 - eps))[:, 2] / (2 * eps)
    tunnel = (_all(dirs, pose, 6.0, 9.0 + eps) - _all(dirs, pose, 6.0, 9.0 - eps))[:, 3]
    for row in range(4):
        for k in range(7):
            if k < 6:
                numeric = columns[k][:, row]
            elif row in (2, 3):
                numeric = canal if row == 2 else tunnel / (2 * eps)
            else:
                continue
            # rays within eps of grazing a surface differ; every other ray agrees
            close = np.abs(numeric - jac[:, row, k]) < 1e-4 * (1.0 + np.abs(numeric))
            assert np.count_nonzero(~close) <= 10, (row, k)


def _lateral_pose() -> np.ndarray:
    """A hole seen as in a lateral shot: the nail across the image, the hole tilted ~10 deg from
    the ray."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec([0.1, -0.15, 0.05]).as_matrix()
    pose[:3, 3] = [3.0, -2.0, 620.0]
    return pose


def _roi_on(truth: np.ndarray, piece: PieceModel, extras: np.ndarray) -> Roi:
    """A noise-free ROI of the piece at ``truth`` with ``extras`` over a level of 3000."""
    centre = K @ truth[:3, 3]
    centre = centre[:2] / centre[2]
    along = K @ (truth[:3, 3] + truth[:3, 0]) / (truth[:3, 3] + truth[:3, 0])[2]
    along = along[:2] - centre
    along /= np.linalg.norm(along)
    image = np.full((1024, 1024), 3000.0)
    scale = K[0, 0] / truth[2, 3]
    roi = Roi(image, K, centre, along, 9.0 * scale, 7.5 * scale)
    t, _ = roi.transmission(truth, piece, extras)
    counts = np.full(roi.shape, 3000.0)
    counts[roi.mask] = 3000.0 * t
    box = roi.box
    image[box[0] : box[1], box[2] : box[3]] = counts
    roi = Roi(image, K, centre, along, 9.0 * scale, 7.5 * scale)
    roi.noise, roi.gain = 1.0, 4.0  # noise-free: the cost in units of a nominal noise
    return roi


def test_fit_recovers_a_moved_pose_from_a_noise_free_roi():
    truth = _lateral_pose()
    piece = PieceModel(R_NAIL, HALF, R_HOLE, 0.5, 1.0)
    # a canal 0.5 mm out, the nail's attenuation as the piece starts, no hardening nor level
    roi = _roi_on(truth, piece, np.array([-0.03, 6.0, 0.5, 0.0, 0.0, 1.0]))
    start = moved(truth, np.array([0.3, -0.2, 5.0, 0.02, -0.015, 0.01]))
    fit = fit_piece(roi, start, piece)
    angle = np.degrees(np.arccos(min(abs(fit.xray_from_hole[:3, 2] @ truth[:3, 2]), 1.0)))
    assert angle < 0.01
    assert np.linalg.norm(fit.xray_from_hole[:2, 3] - truth[:2, 3]) < 0.01
    assert abs(fit.xray_from_hole[2, 3] - truth[2, 3]) < 0.5  # depth: the weak direction


def test_fit_recovers_the_pose_and_a_hardened_nail_under_an_additive_level():
    """A polychromatic, scattered shot's nail: attenuation 0.62/mm at the rim hardening at
    0.04/mm, 20 % of the local level added, blurred by 1.3 px; the fit starts at 0.45/mm with
    neither and a 1.0 px blur, and finds them with the pose (noise-free)."""
    truth = _lateral_pose()
    piece = PieceModel(R_NAIL, HALF, R_HOLE, 0.45, 1.0)
    roi = _roi_on(truth, piece, np.array([-0.03, 6.0, 0.62, 0.04, 0.2, 1.3]))
    assert roi.counts.min() > 0.2 * 3000.0  # the level lifts the darkest ray above a fifth
    start = moved(truth, np.array([0.3, -0.2, 5.0, 0.02, -0.015, 0.01]))
    fit = fit_piece(roi, start, piece)
    angle = np.degrees(np.arccos(min(abs(fit.xray_from_hole[:3, 2] @ truth[:3, 2]), 1.0)))
    assert angle < 0.02
    assert np.linalg.norm(fit.xray_from_hole[:2, 3] - truth[:2, 3]) < 0.02
    assert abs(fit.xray_from_hole[2, 3] - truth[2, 3]) < 1.0
    got = dict(zip(extra_names(), fit.extras, strict=True))
    assert got["mu"] == pytest.approx(0.62, abs=0.03)
    assert got["a"] == pytest.approx(0.2, abs=0.02)
    assert got["s_b"] == pytest.approx(1.3, abs=0.05)


def test_the_attenuation_hardening_and_level_columns_are_the_derivatives():
    """The columns of mu, h_mu, a and the blur against central differences."""
    truth = _lateral_pose()
    piece = PieceModel(R_NAIL, HALF, R_HOLE, 0.5, 1.0)
    centre = K @ truth[:3, 3]
    centre = centre[:2] / centre[2]
    roi = Roi(np.full((1024, 1024), 3000.0), K, centre, np.array([1.0, 0.0]), 200.0, 150.0)
    extras = np.array([-0.03, 6.0, 0.6, 0.05, 0.1, 1.2])
    _, jac = roi.transmission(truth, piece, extras, jacobian=True)
    for j, name in enumerate(extra_names()):
        if name not in ("mu", "h_mu", "a", "s_b"):
            continue
        step = np.zeros_like(extras)
        step[j] = 1e-4
        plus, _ = roi.transmission(truth, piece, extras + step)
        minus, _ = roi.transmission(truth, piece, extras - step)
        numeric = (plus - minus) / 2e-4
        column = jac[:, 6 + j]
        scale = np.abs(numeric).max()
        assert scale > 1e-3, name
        assert np.abs(column - numeric).max() < 2e-3 * scale, name


def test_the_noise_is_the_shot_s_own_and_at_least_a_grey_level_s_rounding():
    """Poisson quanta of gain 1 give gain 1; a shot without quantum noise (its differences
    mostly 0) keeps the rounding of its integer grey levels, so the fit never divides by 0."""
    centre, along = np.array([512.0, 512.0]), np.array([1.0, 0.0])
    noisy = np.random.default_rng(0).poisson(200.0, (1024, 1024)).astype(np.float64)
    assert Roi(noisy, K, centre, along, 60.0, 40.0).gain == pytest.approx(1.0, rel=0.1)
    flat = Roi(np.full((1024, 1024), 200.0), K, centre, along, 60.0, 40.0)
    assert flat.noise == pytest.approx(np.sqrt(1.0 / 12.0) / (2.0 * np.sqrt(200.0)))
    assert flat.gain > 0.0
