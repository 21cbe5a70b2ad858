"""The blur measured from the beads' edge profiles: synthetic spheres of known blur, the twin's
shots at three blurs, and the beads it must skip or refuse."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from navigation.calibration import BlurEstimate, detect_beads, measure_blur
from navigation.calibration.beads import BeadDetections
from navigation.calibration.procedure import CalibrationError, calibrate_from_plate_shots

PHOTONS = 5000.0
GAIN = 8.0  # grey per quantum: the twin's 40000 grey open field at 5000 quanta


def sphere_transmission(shape, centres, radii, mu_per_px, *, shape_e=(0.0, 0.0), supersample=1):
    """exp(-mu * chord) of spheres point-sampled at the pixel centres (or, with
    ``supersample`` > 1, averaged over that many sub-pixels a side: a pixel-integrating
    detector); ``shape_e`` stretches the shadows into ellipses as the cone beam does."""
    n = supersample
    offsets = (np.arange(n) + 0.5) / n - 0.5
    rows, cols = shape
    v = (np.arange(rows)[:, None] + offsets[None, :]).ravel()[:, None]
    u = (np.arange(cols)[:, None] + offsets[None, :]).ravel()[None, :]
    e1, e2 = shape_e
    line = np.zeros((v.size, u.size))
    for (cu, cv), r in zip(centres, radii, strict=True):
        a, b = u - cu, v - cv
        rho2 = ((1 + e1) * a + e2 * b) ** 2 + (e2 * a + (1 - e1) * b) ** 2
        line += mu_per_px * 2.0 * np.sqrt(np.maximum(r * r - rho2, 0.0))
    transmitted = np.exp(-line)
    return transmitted.reshape(rows, n, cols, n).mean(axis=(1, 3))


def shot(transmitted, sigma_px, rng, *, background=None):
    """The twin's detector on a transmission image: one Gaussian blur, quantum noise, uint16."""
    blurred = cv2.GaussianBlur(transmitted.astype(np.float32), (0, 0), sigma_px)
    if background is not None:
        blurred = blurred * background
    counts = rng.poisson(PHOTONS * blurred.astype(np.float64))
    return np.clip(np.rint(counts * GAIN), 0, 65535).astype(np.uint16)


def bead_field(rng, *, size=200, n=3):
    """Centres (sub-pixel, random) and radii (9-14 px, the plate's small beads) on a grid."""
    ticks = (np.arange(n) + 0.5) * size / n
    centres = [(x, y) + rng.uniform(-0.5, 0.5, 2) for y in ticks for x in ticks]
    return centres, rng.uniform(9.0, 14.0, len(centres))


def synthetic(sigma_px, seed, *, supersample=1, n_images=2):
    rng = np.random.default_rng(seed)
    images = []
    for _ in range(n_images):
        centres, radii = bead_field(rng)
        e = rng.uniform(-0.04, 0.04, 2)
        mu = rng.uniform(0.15, 0.35)
        transmitted = sphere_transmission(
            (200, 200), centres, radii, mu, shape_e=e, supersample=supersample
        )
        v, u = np.mgrid[0:200, 0:200] / 200.0
        background = 0.8 + 0.1 * u - 0.05 * v  # a slope across the field (the plate, heel)
        images.append(shot(transmitted, sigma_px, rng, background=background))
    return images


def measure(images, **kwargs) -> BlurEstimate:
    return measure_blur(images, [detect_beads(image) for image in images], **kwargs)


@pytest.mark.parametrize("sigma_px", [0.5, 1.0, 1.5])
def test_spheres_of_a_known_blur_are_measured_within_five_hundredths(sigma_px):
    estimate = measure(synthetic(sigma_px, seed=int(10 * sigma_px)))
    assert estimate.n_beads >= 15
    assert abs(estimate.sigma_px - sigma_px) < 0.05
    assert estimate.sd_px < 0.05
    assert len(estimate.sigmas_px) == estimate.n_beads


def test_a_pixel_integrating_detector_adds_a_twelfth_of_a_square_pixel():
    """Area sampling is a 1 px box on top of the blur: the measured sigma^2 grows by ~1/12."""
    sigma_px, n = 0.6, 4
    estimate = measure(synthetic(sigma_px, seed=3, supersample=n))
    expected = np.sqrt(sigma_px**2 + (1.0 - 1.0 / n**2) / 12.0)  # n x n sub-pixels: 0.662
    assert abs(estimate.sigma_px - expected) < 0.02


def test_no_blur_reads_as_a_kernel_that_hardly_blurs_and_too_much_is_refused():
    rng = np.random.default_rng(4)
    centres, radii = bead_field(rng)
    transmitted = sphere_transmission((200, 200), centres, radii, 0.25)
    counts = rng.poisson(PHOTONS * transmitted)  # no blur at all
    sharp = np.clip(counts * GAIN, 0, 65535).astype(np.uint16)
    assert measure([sharp]).sigma_px < 0.35  # neighbours' taps under 2 % of the centre's
    with pytest.raises(ValueError, match=r"skipped: 9 blur over 3 px"):
        measure([shot(transmitted, 4.0, rng)])


def test_the_fit_recovers_each_beads_centre_and_radius():
    rng = np.random.default_rng(7)
    centres, radii = bead_field(rng)
    image = shot(sphere_transmission((200, 200), centres, radii, 0.25), 1.2, rng)
    estimate = measure([image])
    assert estimate.n_beads == len(centres)
    fitted = np.array([bead.centre_px for bead in estimate.beads])
    nearest = np.linalg.norm(fitted[:, None] - np.array(centres)[None], axis=2).argmin(axis=1)
    assert np.abs(fitted - np.array(centres)[nearest]).max() < 0.05
    radius = np.array([bead.radius_px for bead in estimate.beads])
    assert np.abs(radius - radii[nearest]).max() < 0.1


def test_beads_cut_by_the_edge_or_under_a_lead_sheet_are_skipped():
    rng = np.random.default_rng(5)
    centres, radii = bead_field(rng)
    image = shot(sphere_transmission((200, 200), centres, radii, 0.25), 1.0, rng)
    found = detect_beads(image)
    assert len(found) == 9
    left = int(np.argmin(found.centres_px[:, 0]))
    near_edge = BeadDetections(
        found.centres_px[[left]] - [30.0, 0.0], found.diameters_px[[left]], found.contrast[[left]]
    )
    with pytest.raises(ValueError, match=r"0 bead\(s\) measured, need 1 \(skipped: 1 edge\)"):
        measure_blur([image], [near_edge])
    covered = image.copy()
    covered[:, : int(found.centres_px[left, 0]) + 2] = 0  # a lead sheet up to the first column
    estimate = measure_blur([covered], [found])
    assert estimate.n_beads == 6 and estimate.n_skipped == 3
    assert abs(estimate.sigma_px - 1.0) < 0.05


def test_at_most_the_requested_beads_per_image_are_fitted():
    images = synthetic(1.0, seed=11)
    estimate = measure(images, max_beads_per_image=2)
    assert estimate.n_beads == 4
    assert {bead.image for bead in estimate.beads} == {0, 1}


def test_no_measurable_bead_is_a_clear_error():
    blank = np.full((200, 200), 40000, dtype=np.uint16)
    empty = BeadDetections(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    with pytest.raises(ValueError, match="no beads detected"):
        measure_blur([blank], [empty])
    with pytest.raises(ValueError, match="2 images but 1 sets of detections"):
        measure_blur([blank, blank], [empty])
    images = synthetic(1.0, seed=2, n_images=1)
    with pytest.raises(ValueError, match=r"9 bead\(s\) measured, need 20"):
        measure(images, min_beads=20)


# --- the twin -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def twin():
    from models.scenario import load_scenario
    from sim.scene import build_scene

    scenario = load_scenario()
    return scenario, build_scene(scenario)


def exposure_with_total_blur(scenario, carm, total_px):
    """The scenario's exposure with the intensifier's blur set so that the twin's total blur
    (focal spot at the isocentre's magnification, in quadrature) is ``total_px``; below the focal
    spot's own blur (0.70 px) the focal spot term is switched off."""
    from sim.xray.detector import blur_sigma_px

    focal = blur_sigma_px(carm, replace(scenario.xray, detector_blur_px=0.0))
    if total_px <= focal:
        exposure = replace(scenario.xray, focal_spot_blur=False, detector_blur_px=total_px)
    else:
        exposure = replace(scenario.xray, detector_blur_px=float(np.sqrt(total_px**2 - focal**2)))
    assert blur_sigma_px(carm, exposure) == pytest.approx(total_px, abs=1e-9)
    return exposure


def twin_shots(twin, total_px, n_poses, seed=0):
    from sim.procedure.carm_calibration import PlateProtocol, take_plate_shots

    scenario, scene = twin
    exposure = exposure_with_total_blur(scenario, scene.parts.carm, total_px)
    protocol = PlateProtocol(n_poses=n_poses, tracker_frames=60 if n_poses < 8 else 600)
    shots, _ = take_plate_shots(scene, protocol, np.random.default_rng(seed), exposure)
    return shots


@pytest.mark.parametrize("total_px", [0.5, 1.5])
def test_a_twin_with_half_and_one_and_a_half_pixels_of_blur_is_measured_within_a_tenth(
    twin, total_px
):
    """Two plate shots of the twin, the beads of the raw (distorted) shots, all of them fitted."""
    shots = twin_shots(twin, total_px, n_poses=2)
    estimate = measure([s.image for s in shots], max_beads_per_image=6)
    assert estimate.n_beads >= 10
    assert abs(estimate.sigma_px - total_px) < 0.1  # the figure
    assert abs(estimate.sigma_px - total_px) < 0.03  # what it does: ~0.003 px


@pytest.mark.slow
@pytest.mark.parametrize("total_px", [None, 0.5, 1.5])
def test_the_calibration_carries_the_blur_of_the_twin(twin, total_px):
    """The full 8-shot calibration: the default twin (0.99 px) and the 0.5 and 1.5 px ones."""
    from sim.xray.detector import blur_sigma_px

    scenario, scene = twin
    if total_px is None:
        total_px = blur_sigma_px(scene.parts.carm, scenario.xray)  # 0.987
    result = calibrate_from_plate_shots(twin_shots(twin, total_px, 8), scene.parts.plate)
    assert result.blur.n_beads >= 24
    assert abs(result.blur_sigma_px - total_px) < 0.1
    assert abs(result.blur_sigma_px - total_px) < 0.02  # what it does: ~0.003 px


@pytest.mark.slow
def test_a_calibration_whose_blur_cannot_be_measured_is_refused(twin, monkeypatch):
    from navigation.calibration import procedure

    _, scene = twin
    monkeypatch.setattr(procedure, "MIN_BLUR_BEADS", 1000)
    shots = twin_shots(twin, 1.0, 8)
    with pytest.raises(CalibrationError, match=r"the blur cannot be measured: .* need 1000"):
        calibrate_from_plate_shots(shots, scene.parts.plate)
