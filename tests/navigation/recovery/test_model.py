"""Model-based recovery (issue 5): rendered shots within +-10 deg, blank and empty shots."""

import dataclasses
import time

import numpy as np
import pytest

from models.catalogue import load_part
from models.recovery_settings import ModelSettings
from models.scenario import load_scenario
from navigation.recovery import ModelRecoverer
from navigation.recovery.model import axis_spread
from sim.cases import make_cases, score_method

from .setups import imaging

N_CASES = 3  # the default tests use the first three; the slow score all of SLOW_CASES
SLOW_CASES = 8


def recover_model(image, K, nail, blur_px, settings=None, initial=None):
    recoverer = ModelRecoverer(nail, settings or ModelSettings())
    return recoverer.recover(image, imaging(K, blur_px), initial=initial)


@pytest.fixture(scope="module")
def nail():
    return load_part("nails", "t2_femoral_11")


@pytest.fixture(scope="module")
def base():
    base = load_scenario()
    return dataclasses.replace(base, xray=dataclasses.replace(base.xray, distortion=False))


@pytest.fixture(scope="module")
def cases(base):
    return make_cases(N_CASES, seed=5, carm_range_deg=10.0, base=base)


@pytest.mark.slow
def test_model_scores_within_ten_degrees(base, nail, blur_px):
    cases = make_cases(SLOW_CASES, seed=5, carm_range_deg=10.0, base=base)
    start = time.perf_counter()
    score = score_method(lambda case: recover_model(case.image, case.K, nail, blur_px), cases)
    per_shot = (time.perf_counter() - start) / len(cases)
    summary = score.summary()
    print("\nmodel, +-10 deg:", {k: round(v, 3) for k, v in summary.items()})
    print(f"time per shot {per_shot:.1f} s; refusals: {score.reasons}")
    assert score.refused <= len(cases) // 2
    assert summary["false_positives"] == 0
    assert summary["angle_mean_deg"] < 1.0
    assert summary["position_mean_mm"] < 0.5


def test_one_shot_is_recovered_close_to_the_truth(cases, nail, blur_px):
    """The default run's quick check on one case (the sweeps are slow): answered, each hole
    within 0.5 deg and 0.3 mm of the truth (it gives 0.21 / 0.32 deg, 0.06 / 0.10 mm)."""
    score = score_method(lambda case: recover_model(case.image, case.K, nail, blur_px), cases[:1])
    assert score.refused == 0, score.reasons
    assert len(score.angle_deg) == 2
    assert score.angle_deg.max() < 0.5
    assert score.position_mm.max() < 0.3
    # the fit's own 1-sd spread of each axis: the size of the errors the one-shot sweeps
    # measure (0.1-0.2 deg, some hundredths of a mm; docs/results.md)
    for quality in score.outcomes[0].quality.values():
        assert 0.02 < quality["axis_sd_deg"] < 0.5, quality
        assert 0.002 < quality["position_sd_mm"] < 0.2, quality


def test_the_axis_spread_is_the_pose_covariance_across_the_axis():
    """Rotations about the axis and shifts along it do not move the axis; the others add."""
    z = np.array([0.0, 0.0, 1.0])
    cov = np.diag([0.01, 0.04, 9.0, np.radians(0.3) ** 2, np.radians(0.4) ** 2, 1.0])
    sd_deg, sd_mm = axis_spread(cov, z)
    assert sd_deg == pytest.approx(0.5, rel=1e-9) and sd_mm == pytest.approx(np.sqrt(0.05))
    assert axis_spread(cov, np.array([1.0, 0.0, 0.0]))[0] == pytest.approx(
        np.degrees(np.sqrt(np.radians(0.4) ** 2 + 1.0))
    )


def _truth_frame(axis, toward_proximal):
    """A hole frame on the true axis (z) with x across it toward the nail's proximal side."""
    z = axis.direction / np.linalg.norm(axis.direction)
    x = toward_proximal - z * (toward_proximal @ z)
    frame = np.eye(4)
    frame[:3, :3] = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
    frame[:3, 3] = axis.point_mm
    return frame


def test_a_given_start_is_fitted_to_the_likelihood_s_optimum(cases, nail, blur_px):
    """``initial`` (e.g. the previous shot's answer through the tracker): the truth moved by
    1 mm and 1 deg, fitted on the full shot alone, lands where the search from the detectors
    does (the shot's own optimum, within 0.12 deg: with the nail's attenuation, its hardening
    and the additive level free, the optimum is flatter and the fits stop apart by up to
    0.09 deg)."""
    from scipy.spatial.transform import Rotation

    from navigation.geometry import angle_between

    case = cases[1]
    truth = case.truth_xray
    proximal = truth["distal_2"].point_mm - truth["distal_1"].point_mm
    initial = {}
    for name, axis in truth.items():
        frame = _truth_frame(axis, proximal)
        turn = Rotation.from_rotvec(np.radians([1.0, 0.0, 0.0])).as_matrix()
        frame[:3, :3] = turn @ frame[:3, :3]
        frame[:3, 3] += [1.0, 0.0, 0.0]
        initial[name] = frame
    given = recover_model(case.image, case.K, nail, blur_px, initial=initial)
    searched = recover_model(case.image, case.K, nail, blur_px)
    assert given.ok and searched.ok, (given.reason, searched.reason)
    for a, b in zip(given.holes, searched.holes, strict=True):
        assert np.degrees(angle_between(a.axis_xray, b.axis_xray)) < 0.12
        offset = a.axis_xray.point_mm - b.axis_xray.point_mm
        assert np.linalg.norm(offset[:2]) < 0.1
        # depth, the weak direction, flatter still with the attenuation, its hardening and the
        # additive level free: the fits stop within 0.6 mm of each other along the ray
        assert abs(offset[2]) < 0.6
    # the start is used, not searched around: each hole started at its tilt's mirror (about its
    # own ray) stays there, and the mirrors of two holes seen from different rays disagree
    mirrored = {}
    for name, axis in truth.items():
        ray = axis.point_mm / np.linalg.norm(axis.point_mm)
        z = axis.direction / np.linalg.norm(axis.direction)
        mirrored[name] = _truth_frame(type(axis)(axis.point_mm, 2 * (z @ ray) * ray - z), proximal)
    result = recover_model(case.image, case.K, nail, blur_px, initial=mirrored)
    assert not result.ok and "axes disagree" in result.reason


def test_the_answer_does_not_depend_on_the_fit_threads(cases, nail, blur_px):
    threaded = recover_model(cases[2].image, cases[2].K, nail, blur_px)
    one_thread = dataclasses.replace(ModelSettings(), fit_threads=1)
    serial = recover_model(cases[2].image, cases[2].K, nail, blur_px, one_thread)
    assert threaded.ok == serial.ok and threaded.reason == serial.reason
    for a, b in zip(threaded.holes, serial.holes, strict=True):
        # the same fits; only BLAS's rounding may differ with its thread count
        np.testing.assert_allclose(a.axis_xray.direction, b.axis_xray.direction, atol=1e-9)
        np.testing.assert_allclose(a.axis_xray.point_mm, b.axis_xray.point_mm, atol=1e-6)


def test_blank_shot_is_refused(cases, nail, blur_px):
    blank = np.full_like(cases[0].image, 30000)
    result = recover_model(blank, cases[0].K, nail, blur_px)
    assert not result.ok and "blank" in result.reason


def test_nail_out_of_view_is_refused(base, nail, blur_px):
    carm = dataclasses.replace(base.carm, slide_mm=base.carm.slide_mm + 300.0)
    case = make_cases(1, seed=1, carm_range_deg=0.0, base=dataclasses.replace(base, carm=carm))[0]
    result = recover_model(case.image, case.K, nail, blur_px)
    assert not result.ok
    assert result.holes == ()


def test_wrong_inputs(cases, nail, blur_px):
    with pytest.raises(TypeError):
        ModelRecoverer("t2_femoral_11")
    result = recover_model(cases[0].image.astype(np.float32), cases[0].K, nail, blur_px)
    assert not result.ok and "uint16" in result.reason
    unmeasured = recover_model(cases[0].image, cases[0].K, nail, None)
    assert not unmeasured.ok and "no measured detector blur" in unmeasured.reason
