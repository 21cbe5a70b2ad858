import numpy as np
import pytest

from models.catalogue import load_part
from models.recovery_settings import ToolcurveSettings
from navigation.recovery.result import RecoveryRefused
from navigation.recovery.toolcurve import (
    ToolCurve,
    ToolcurveRecoverer,
    exposed_field,
    hole_areas,
)
from sim.cases import axis_errors
from sim.procedure.tool_curve import (
    PROTOCOL_DEG,
    TEST_DEG,
    build_tool_curve,
    ray_tilt_deg,
    render_tilts,
)

from .setups import imaging

NAIL = load_part("nails", "t2_femoral_11")


def recover_toolcurve(image, K, curves, nail, sign=1, refuse_ambiguous=False):
    settings = ToolcurveSettings(refuse_ambiguous=refuse_ambiguous)
    return ToolcurveRecoverer(nail, curves, settings, sign=sign).recover(image, imaging(K))


@pytest.fixture(scope="module")
def database():
    return build_tool_curve(PROTOCOL_DEG, seed=0)


@pytest.fixture(scope="module")
def test_shots():
    return render_tilts(TEST_DEG, seed=1)


def test_curve_is_monotonic_and_fits(database):
    curves, table = database
    for i, (name, curve) in enumerate(curves.items()):
        rows = table[table[:, 1] == i]
        order = np.argsort(rows[:, 2])
        assert np.all(np.diff(rows[order, 3]) < 0), name  # the measured areas shrink
        residual = rows[:, 3] - curve.area(rows[:, 2])
        span = rows[:, 3].max() - rows[:, 3].min()
        assert np.abs(residual).max() < 0.05 * span, name


def test_angle_from_area_inverts_and_refuses_outside():
    curve = ToolCurve((1200.0, -30.0, -0.2), 0.0, 20.0)
    for angle in (0.0, 3.3, 10.0, 20.0):
        assert curve.angle_from_area(float(curve.area(angle))) == pytest.approx(angle, abs=1e-6)
    assert curve.angle_from_area(1205.0) == 0.0  # clipped just above the range
    with pytest.raises(RecoveryRefused, match="outside the tool curve"):
        curve.angle_from_area(2000.0)
    with pytest.raises(ValueError, match="not decreasing"):
        ToolCurve.fit(np.array([0.0, 5.0, 10.0]), np.array([1.0, 2.0, 3.0]))


def test_hole_areas_finds_two_elliptic_holes(test_shots):
    blobs, band = hole_areas(test_shots[4].image)  # 10 deg
    assert len(blobs) == 2
    for blob in blobs:
        assert blob.fill > 0.9 and blob.minor_px < blob.major_px
        # the tilt is about the vertical (across the nail): the major axis runs across the band
        across = abs(
            np.cos(blob.major_angle_rad) * band.direction[0]
            + np.sin(blob.major_angle_rad) * band.direction[1]
        )
        assert across < 0.3
    assert 60.0 < band.width_px < 100.0  # 11 mm at ~1.6x magnification, 0.22 mm px


def _intensifier_shot(nail_level: float, seed: int = 0) -> np.ndarray:
    """A synthetic lateral through an intensifier: black outside the round field, soft tissue
    near full scale, the bone's shaft, and the nail (two 18 px holes) at ``nail_level``: on a
    shot with scatter and glare the nail is a third of the bone's level, not near black."""
    v, u = np.mgrid[0:1024, 0:1024]
    image = np.full((1024, 1024), 250.0)
    image[(v > 380) & (v < 600)] = 127.0  # the shaft, entering from the field's left edge
    nail = (v > 462) & (v < 538) & (u < 730)
    image[nail] = nail_level
    for cu in (410.0, 620.0):
        image[nail & ((u - cu) ** 2 + (v - 500.0) ** 2 < 18.0**2)] = 127.0
    image[(u - 511.5) ** 2 + (v - 511.5) ** 2 > 500.0**2] = 0.0
    image += np.random.default_rng(seed).normal(0.0, 3.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint16)


@pytest.mark.parametrize("nail_level", [68.0, 2.0])
def test_the_band_is_the_darkest_class_inside_the_field_not_the_black_outside(nail_level):
    blobs, band = hole_areas(_intensifier_shot(nail_level))
    assert band.tip_px[0] == pytest.approx(730.0, abs=3.0)  # the end inside the field
    assert band.width_px == pytest.approx(75.0, abs=3.0)  # rows 463-537
    holes = sorted(blobs, key=lambda b: -b.area_px)[:2]
    assert sorted(b.centre_px[0] for b in holes) == pytest.approx([410.0, 620.0], abs=1.0)
    for blob in holes:  # the pixel count of a disc of radius 18 px, to its rim
        assert blob.area_px == pytest.approx(np.pi * 18.0**2, rel=0.05)
        assert blob.fill > 0.9


def test_the_exposed_field_is_the_round_field_less_its_soft_edge():
    smooth = _intensifier_shot(68.0).astype(np.float32)
    field = exposed_field(smooth)
    radius = np.sqrt(field.sum() / np.pi)
    assert radius == pytest.approx(500.0 - ToolcurveSettings().field_margin_px, abs=2.0)
    assert exposed_field(np.full((64, 64), 100.0, np.float32)).all()  # no field edge: all


def test_seed000_protocol_tilt_errors(database, test_shots):
    curves, _ = database
    errors, rows = [], []
    for shot in test_shots:
        recovery = recover_toolcurve(shot.image, shot.K, curves, NAIL)
        assert recovery.ok, recovery.reason
        assert recovery.quality["sign_ambiguous"] == 1.0
        row = [shot.orbital_deg]
        for hole in recovery.holes:
            truth = shot.truth_xray[hole.name]
            tilt_error = abs(hole.quality["tilt_deg"] - ray_tilt_deg(truth))
            mirror = recover_toolcurve(shot.image, shot.K, curves, NAIL, sign=-1)
            mirror_hole = {h.name: h for h in mirror.holes}[hole.name]
            angle, distance = min(
                axis_errors(hole.axis_xray, truth), axis_errors(mirror_hole.axis_xray, truth)
            )
            errors.append(tilt_error)
            row += [tilt_error, angle, distance]
        rows.append(row)
    print("\norbital_deg | distal_1 |tilt err| axis err (best sign) dist | distal_2 ...")
    for r in rows:
        print(
            f"{r[0]:5.1f} | {r[1]:5.2f} deg {r[2]:5.2f} deg {r[3]:5.2f} mm "
            f"| {r[4]:5.2f} deg {r[5]:5.2f} deg {r[6]:5.2f} mm"
        )
    print(f"mean |tilt error| {np.mean(errors):.2f} deg (seed 000: ~1 deg)")
    assert np.mean(errors) < 2.0


def test_sign_ambiguity_same_magnitude(database):
    curves, _ = database
    plus, minus = render_tilts((12.0, -12.0), seed=2)
    rp = recover_toolcurve(plus.image, plus.K, curves, NAIL)
    rm = recover_toolcurve(minus.image, minus.K, curves, NAIL)
    assert rp.ok and rm.ok
    # +12 and -12 deg mirror the shot about the central ray: distal_1 at +12 and distal_2 at -12
    # lean the same |12 - 1.4| deg from their rays and get the same area, so the same magnitude.
    p1, p2 = (h.quality["tilt_deg"] for h in rp.holes)
    m1, m2 = (h.quality["tilt_deg"] for h in rm.holes)
    print(f"\n+12 deg: {p1:.2f} {p2:.2f}; -12 deg: {m1:.2f} {m2:.2f} (distal_1, distal_2)")
    assert p1 == pytest.approx(m2, abs=1.0)
    assert all(h.quality["sign_ambiguous"] == 1.0 for h in rp.holes + rm.holes)
    refused = recover_toolcurve(plus.image, plus.K, curves, NAIL, refuse_ambiguous=True)
    assert not refused.ok and "sign ambiguous" in refused.reason


def test_refuses_blank_and_nail_out_of_view(database, test_shots):
    curves, _ = database
    K = test_shots[0].K
    blank = np.full((1024, 1024), 1000, np.uint16)
    refused = recover_toolcurve(blank, K, curves, NAIL)
    assert not refused.ok and "blank" in refused.reason
    (away,) = render_tilts((0.0,), seed=3, leg_position_mm=(0.0, 0.0, 1400.0))
    refused = recover_toolcurve(away.image, away.K, curves, NAIL)
    assert not refused.ok
    assert "nail" in refused.reason or "holes" in refused.reason
