"""Fronto-parallel recovery and the positioning aid on rendered lateral shots (seed 001)."""

from dataclasses import replace

import numpy as np
import pytest

from models.catalogue import load_part
from models.recovery_settings import FrontoparallelSettings
from models.scenario import load_scenario
from navigation.calibration import Distortion
from navigation.recovery import (
    FrontoparallelRecoverer,
    ImagingSetup,
    positioning_aid,
    resolve_sign,
)
from navigation.recovery.ellipse import fit_ellipse, orthogonal_distances
from sim.cases import axis_errors, make_cases, true_axes_xray
from sim.scene import build_scene
from sim.xray.shot import take_shot

K = load_part("carms", "generic_9in").intrinsics()
NONE = Distortion()
MIN_AXIS_RATIO = FrontoparallelSettings().min_axis_ratio
PAPER = FrontoparallelSettings(max_tilt_deg=90.0)  # the paper's method: the ratio test alone


def recover_frontoparallel(image, K, distortion, nail, size_px=(1024, 1024), settings=PAPER):
    setup = ImagingSetup.uncalibrated_pose(K, size_px, None, distortion)
    return FrontoparallelRecoverer(nail, settings).recover(image, setup)


@pytest.fixture(scope="module")
def base():
    s = load_scenario()
    return replace(s, xray=replace(s.xray, distortion=False))


@pytest.fixture(scope="module")
def nail(base):
    return load_part("nails", base.nail.design)


def _pixel(point):
    p = K @ point
    return p[:2] / p[2]


def test_geometric_ellipse_fit_recovers_a_noisy_ellipse():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2 * np.pi, 200)
    cx, cy, a, b, phi = 100.0, 50.0, 19.0, 16.0, 0.4
    x = cx + a * np.cos(t) * np.cos(phi) - b * np.sin(t) * np.sin(phi)
    y = cy + a * np.cos(t) * np.sin(phi) + b * np.sin(t) * np.cos(phi)
    pts = np.column_stack([x, y]) + rng.normal(0, 0.3, (200, 2))
    e = fit_ellipse(pts)
    assert np.allclose(e.centre_px, (cx, cy), atol=0.1)
    assert abs(e.major_px - a) < 0.1 and abs(e.minor_px - b) < 0.1
    assert abs(e.angle_rad - phi) < 0.02
    assert 0.2 < e.residual_px < 0.4
    exact = orthogonal_distances((cx, cy, a, b, phi), [[cx + a + 2, cy + 2 * np.tan(phi) * 0]])
    assert exact.shape == (1,)


def test_nearly_frontoparallel_shots(base, nail):
    """The paper's method (its ratio test alone) on shots within 1.5 deg of lateral."""
    cases = make_cases(8, seed=11, carm_range_deg=1.5, base=base)
    rows, centre_errors = [], []
    for i, case in enumerate(cases):
        r = recover_frontoparallel(case.image, K, NONE, nail, size_px=(1024, 1024))
        if not r.ok:
            rows.append(
                f"{i:2d} {case.angular_deg:+5.2f} {case.orbital_deg:+5.2f}  refused: {r.reason}"
            )
            continue
        for h in r.holes:
            truth = case.truth_xray[h.name]
            du = np.array([h.quality["centre_u_px"], h.quality["centre_v_px"]]) - _pixel(
                truth.point_mm
            )
            angle, dist = axis_errors(h.axis_xray, truth)
            centre_errors.append(np.linalg.norm(du))
            rows.append(
                f"{i:2d} {case.angular_deg:+5.2f} {case.orbital_deg:+5.2f} {h.name} "
                f"centre {np.linalg.norm(du):.2f} px  angle {angle:.2f} deg  dist {dist:.3f} mm "
                f"ratio {h.quality['axis_ratio']:.3f} res {h.quality['residual_px']:.2f}"
            )
            rows[-1] += f" depth {h.quality['depth_mm'] - truth.point_mm[2]:+.1f} mm"
    print("\ncase angular orbital hole: centre error, axis angle / distance error")
    print("\n".join(rows))
    ok = [r for r in rows if "refused" not in r]
    assert len(ok) >= 6, "most nearly fronto-parallel shots should be recovered"
    assert max(centre_errors) < 1.0
    angles = [float(r.split("angle ")[1].split()[0]) for r in ok]
    dists = [float(r.split("dist ")[1].split()[0]) for r in ok]
    print(
        f"mean angle {np.mean(angles):.2f} deg, max {np.max(angles):.2f}; mean dist "
        f"{np.mean(dists):.3f} mm"
    )
    assert np.mean(angles) < 3.0
    assert np.mean(dists) < 0.5


def test_a_hole_tilted_from_its_ray_is_refused_with_the_tilt_that_would_be_the_error(nail):
    """At true lateral a straight nail's holes are off the central ray, so their own rays are
    tilted from their axes (1.3 deg here, 2.8 deg between the holes' rays): the paper's method
    takes the axis on the ray and answers that far off; by default the outline's tilt refuses
    it, and the refusal's figure is the answer's error."""
    straight = load_scenario("models/scenes/straight_nail.toml")
    straight = replace(straight, xray=replace(straight.xray, distortion=False))
    image, truth = _Shooter(straight)(0.0, 0.0)
    paper = recover_frontoparallel(image, K, NONE, nail)
    assert paper.ok
    errors = {h.name: axis_errors(h.axis_xray, truth[h.name])[0] for h in paper.holes}
    assert max(errors.values()) > 1.0  # a false positive by issue 5's rule
    refused = recover_frontoparallel(image, K, NONE, nail, settings=FrontoparallelSettings())
    assert not refused.ok and "from its ray > 0.5" in refused.reason
    assert refused.quality["max_tilt_deg"] == pytest.approx(max(errors.values()), abs=0.4)


def test_blank_and_wrong_shots_refused(nail):
    blank = np.full((1024, 1024), 3000, np.uint16)
    r = recover_frontoparallel(blank, K, NONE, nail)
    assert not r.ok and "blank" in r.reason
    assert not recover_frontoparallel(blank.astype(np.float32), K, NONE, nail).ok
    noise = np.random.default_rng(0).poisson(3000, (1024, 1024)).astype(np.uint16)
    r = recover_frontoparallel(noise, K, NONE, nail)
    assert not r.ok and "nail band" in r.reason


class _Shooter:
    def __init__(self, scenario):
        self.scenario = scenario
        self.rng = np.random.default_rng(5)
        self.shots = 0

    def __call__(self, angular_deg, orbital_deg):
        s = replace(
            self.scenario,
            carm=replace(self.scenario.carm, angular_deg=angular_deg, orbital_deg=orbital_deg),
        )
        scene = build_scene(s)
        data = scene.make_data()
        image = take_shot(scene, data, s.xray, self.rng)
        self.shots += 1
        return image, true_axes_xray(scene, data)


@pytest.mark.parametrize("angular, orbital", [(8.0, 0.0), (0.0, -8.0), (5.0, 6.0)])
def test_eight_degrees_off_refused_and_the_aid_brings_it_back(base, nail, angular, orbital):
    shoot = _Shooter(base)
    pose = np.array([angular, orbital])
    image, _ = shoot(*pose)
    first = recover_frontoparallel(image, K, NONE, nail)
    assert not first.ok and "too elliptic" in first.reason
    aid0 = positioning_aid(first)
    assert aid0.score > 1 - MIN_AXIS_RATIO
    move = np.array([aid0.angular_deg, aid0.orbital_deg])
    pose = pose + move  # trial: one of the two signs
    image, truth = shoot(*pose)
    r = recover_frontoparallel(image, K, NONE, nail)
    if not r.ok:  # the aid's loop: the second shot tells the sign
        remaining = resolve_sign(aid0, tuple(move), positioning_aid(r))
        pose = pose + np.array(remaining)
        image, truth = shoot(*pose)
        r = recover_frontoparallel(image, K, NONE, nail)
    errors = [axis_errors(h.axis_xray, truth[h.name]) for h in r.holes]
    print(
        f"\nstart ({angular:+.0f}, {orbital:+.0f}) -> pose ({pose[0]:+.2f}, {pose[1]:+.2f}) after "
        f"{shoot.shots} shots: {r.status} {r.reason or ''} ratios "
        f"{[round(h.quality['axis_ratio'], 3) for h in r.holes]} errors (deg, mm) "
        f"{[(round(a, 2), round(d, 3)) for a, d in errors]}"
    )
    assert r.ok, r.reason
    assert shoot.shots <= 3
    # the round pose is not (0, 0): the default nail is bent (lateral -4.5 mm)
    assert np.mean([a for a, _ in errors]) < 3.0  # max was 3.1 deg at (5, 6)
