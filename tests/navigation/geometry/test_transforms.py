"""Tests for navigation.geometry.transforms: the a_from_b convention, inverses, quaternions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigation.geometry import (
    apply_points,
    apply_vectors,
    check_transform,
    compose,
    from_quat_wxyz,
    from_rotvec,
    invert,
    make_transform,
    quat_wxyz,
    rotation_angle_between,
    rotation_part,
    translation_distance,
    translation_part,
)

PROPERTY = settings(max_examples=100, deadline=None, derandomize=True, database=None)

# Inputs are drawn from fixed pools: hand-picked edge cases first (identity, half turns with
# w = 0, tiny angles, unnormalised), then seeded random values. Drawing an index is much cheaper
# than drawing floats, keeps 100 examples per property fast, and shrinks toward the edge cases.
_RNG = np.random.default_rng(20240611)
EDGE_QUATERNIONS = [
    np.array([1.0, 0.0, 0.0, 0.0]),
    np.array([-1.0, 0.0, 0.0, 0.0]),
    np.array([0.0, 1.0, 0.0, 0.0]),
    np.array([0.0, 0.0, -1.0, 0.0]),
    np.array([0.0, -1.0, -1.0, -1.0]),
    np.array([1.0, 1e-9, 0.0, 0.0]),
    np.array([-0.5, 0.5, -0.5, 0.5]),
    np.array([3.0, -4.0, 0.0, 12.0]),
]
quaternions = st.sampled_from(EDGE_QUATERNIONS + list(_RNG.normal(size=(400, 4))))
vectors_mm = st.sampled_from([np.zeros(3), *_RNG.uniform(-1000.0, 1000.0, (400, 3))])
_TRANSLATIONS_MM = _RNG.uniform(-1000.0, 1000.0, (len(EDGE_QUATERNIONS) + 400, 3))
transforms = st.sampled_from(
    [from_quat_wxyz(q, np.zeros(3)) for q in EDGE_QUATERNIONS]
    + [
        from_quat_wxyz(q, t)
        for q, t in zip(
            EDGE_QUATERNIONS + list(_RNG.normal(size=(400, 4))), _TRANSLATIONS_MM, strict=True
        )
    ]
).map(np.copy)
point_arrays = st.sampled_from(
    [_RNG.uniform(-1000.0, 1000.0, shape) for shape in [(3,), (7, 3), (2, 4, 3)] * 100]
)


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def canonical(quat: np.ndarray) -> np.ndarray:
    quat = quat / np.linalg.norm(quat)
    return -quat if quat[np.flatnonzero(quat)[0]] < 0 else quat


# --- construction ---------------------------------------------------------------------------


def test_make_transform_places_rotation_translation_and_bottom_row() -> None:
    t = make_transform(rot_z(0.3), [1.0, -2.0, 3.5])
    assert t.dtype == np.float64
    assert t.shape == (4, 4)
    np.testing.assert_array_equal(t[:3, :3], rot_z(0.3))
    np.testing.assert_array_equal(t[:3, 3], [1.0, -2.0, 3.5])
    np.testing.assert_array_equal(t[3], [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    ("rotation", "translation", "match"),
    [
        (np.eye(3)[:2], np.zeros(3), r"rotation: expected shape \(3, 3\)"),
        (np.eye(3), np.zeros(4), r"translation_mm: expected shape \(3,\)"),
        (np.eye(3), [0.0, np.nan, 0.0], "translation_mm: contains non-finite"),
        (2.0 * np.eye(3), np.zeros(3), "make_transform: rotation not orthonormal"),
    ],
)
def test_make_transform_rejects_bad_input(rotation, translation, match) -> None:
    with pytest.raises(ValueError, match=match):
        make_transform(rotation, translation)


def test_from_rotvec_quarter_turn_about_z() -> None:
    t = from_rotvec([0.0, 0.0, np.pi / 2], [10.0, 0.0, 0.0])
    np.testing.assert_allclose(t[:3, :3], rot_z(np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(apply_points(t, [1.0, 0.0, 0.0]), [10.0, 1.0, 0.0], atol=1e-14)


def test_from_quat_wxyz_is_scalar_first() -> None:
    half = np.pi / 8  # rotation of pi/4 about +z
    t = from_quat_wxyz([np.cos(half), 0.0, 0.0, np.sin(half)], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(t[:3, :3], rot_z(np.pi / 4), atol=1e-15)
    np.testing.assert_allclose(quat_wxyz(np.eye(4)), [1.0, 0.0, 0.0, 0.0], atol=0.0)


def test_from_quat_wxyz_normalises_and_rejects_zero() -> None:
    t = from_quat_wxyz([0.0, 0.0, 0.0, 5.0], [1.0, 2.0, 3.0])  # pi about z, scaled
    np.testing.assert_allclose(t[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    with pytest.raises(ValueError, match="quat_wxyz: zero-norm"):
        from_quat_wxyz([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])


@PROPERTY
@given(quaternions, vectors_mm)
def test_quaternion_round_trip_and_sign(quat, translation) -> None:
    t = from_quat_wxyz(quat, translation)
    recovered = quat_wxyz(t)
    assert abs(np.linalg.norm(recovered) - 1.0) < 1e-12
    assert recovered[0] >= 0.0
    expected = quat / np.linalg.norm(quat)
    sign = 1.0 if recovered @ expected > 0 else -1.0  # q and -q are the same rotation
    np.testing.assert_allclose(recovered, sign * expected, atol=1e-9)
    if abs(expected[0]) > 1e-6:  # away from w = 0 the canonical sign is w > 0
        np.testing.assert_allclose(recovered, canonical(quat), atol=1e-9)
    np.testing.assert_allclose(from_quat_wxyz(-quat, translation), t, atol=1e-12)
    np.testing.assert_allclose(from_quat_wxyz(recovered, translation), t, atol=1e-12)
    np.testing.assert_array_equal(translation_part(t), translation)


# --- parts, inverse, composition -------------------------------------------------------------


def test_parts_are_copies() -> None:
    t = from_rotvec([0.1, 0.2, 0.3], [4.0, 5.0, 6.0])
    before = t.copy()
    rotation_part(t)[0, 0] = 99.0
    translation_part(t)[0] = 99.0
    np.testing.assert_array_equal(t, before)
    np.testing.assert_array_equal(translation_part(t), [4.0, 5.0, 6.0])


@PROPERTY
@given(transforms)
def test_invert_round_trip(a_from_b) -> None:
    b_from_a = invert(a_from_b)
    np.testing.assert_allclose(a_from_b @ b_from_a, np.eye(4), rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(b_from_a @ a_from_b, np.eye(4), rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(b_from_a[:3, :3], a_from_b[:3, :3].T)
    np.testing.assert_array_equal(b_from_a[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(invert(b_from_a), a_from_b, rtol=0.0, atol=1e-9)


@PROPERTY
@given(transforms, transforms, transforms)
def test_compose_is_associative_matrix_product(a_from_b, b_from_c, c_from_d) -> None:
    a_from_d = compose(a_from_b, b_from_c, c_from_d)
    np.testing.assert_allclose(a_from_d, (a_from_b @ b_from_c) @ c_from_d, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a_from_d, a_from_b @ (b_from_c @ c_from_d), rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        a_from_d, compose(compose(a_from_b, b_from_c), c_from_d), rtol=0.0, atol=1e-9
    )
    np.testing.assert_allclose(
        invert(a_from_d), compose(invert(c_from_d), invert(b_from_c), invert(a_from_b)), atol=1e-9
    )


def test_compose_chain_naming_order() -> None:
    # a_from_b: pure shift by +x; b_from_c: quarter turn about z. A point at x=1 in c goes to
    # (0, 1, 0) in b and (1, 1, 0) in a; the wrong order would give (0, 2, 0).
    a_from_b = make_transform(np.eye(3), [1.0, 0.0, 0.0])
    b_from_c = make_transform(rot_z(np.pi / 2), [0.0, 0.0, 0.0])
    a_from_c = compose(a_from_b, b_from_c)
    np.testing.assert_allclose(apply_points(a_from_c, [1.0, 0.0, 0.0]), [1.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        apply_points(compose(b_from_c, a_from_b), [1.0, 0.0, 0.0]), [0.0, 2.0, 0.0], atol=1e-15
    )


def test_compose_edge_cases() -> None:
    t = from_rotvec([0.0, 0.5, 0.0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(compose(), np.eye(4))
    np.testing.assert_array_equal(compose(t), t)
    assert compose(t) is not t


@PROPERTY
@given(transforms, transforms, point_arrays)
def test_apply_points_matches_homogeneous_product(a_from_b, b_from_c, points_c) -> None:
    homogeneous = np.concatenate([points_c, np.ones((*points_c.shape[:-1], 1))], axis=-1)
    expected = (homogeneous @ a_from_b.T)[..., :3]
    points_a = apply_points(a_from_b, points_c)
    assert points_a.shape == points_c.shape
    np.testing.assert_allclose(points_a, expected, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(
        apply_points(compose(a_from_b, b_from_c), points_c),
        apply_points(a_from_b, apply_points(b_from_c, points_c)),
        rtol=0.0,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        apply_points(invert(a_from_b), points_a), points_c, rtol=0.0, atol=1e-9
    )


@PROPERTY
@given(transforms, point_arrays)
def test_apply_vectors_rotates_only(a_from_b, vectors_b) -> None:
    vectors_a = apply_vectors(a_from_b, vectors_b)
    shifted = a_from_b.copy()
    shifted[:3, 3] += 123.0
    np.testing.assert_array_equal(apply_vectors(shifted, vectors_b), vectors_a)
    np.testing.assert_allclose(vectors_a, vectors_b @ a_from_b[:3, :3].T, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(vectors_a, axis=-1), np.linalg.norm(vectors_b, axis=-1), atol=1e-9
    )


def test_apply_rejects_bad_point_shape() -> None:
    with pytest.raises(ValueError, match=r"points_b: expected shape \(\.\.\., 3\)"):
        apply_points(np.eye(4), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="vectors_b"):
        apply_vectors(np.eye(4), np.zeros(4))


# --- check_transform -------------------------------------------------------------------------


def _bad(edit) -> np.ndarray:
    t = from_rotvec([0.2, -0.1, 0.4], [10.0, 20.0, 30.0])
    edit(t)
    return t


BAD_TRANSFORMS = {
    "shape": (np.eye(4)[:3], r"expected shape \(4, 4\)"),
    "nan": (_bad(lambda t: t.__setitem__((0, 3), np.nan)), "non-finite"),
    "inf": (_bad(lambda t: t.__setitem__((1, 1), np.inf)), "non-finite"),
    "bottom_row": (
        _bad(lambda t: t.__setitem__((3, 2), 1e-3)),
        r"bottom row .* not \[0, 0, 0, 1\]",
    ),
    "scaled": (
        _bad(lambda t: t.__setitem__((slice(0, 3), slice(0, 3)), 1.01 * t[:3, :3])),
        "orthonormal",
    ),
    "sheared": (_bad(lambda t: t.__setitem__((0, 1), t[0, 1] + 1e-3)), "orthonormal"),
    "reflection": (np.diag([1.0, 1.0, -1.0, 1.0]), "determinant is -1"),
    "text": ([["a"] * 4] * 4, "not a numeric array"),
}


@pytest.mark.parametrize("case", sorted(BAD_TRANSFORMS))
def test_check_transform_rejects_each_bad_case_by_name(case) -> None:
    transform, problem = BAD_TRANSFORMS[case]
    with pytest.raises(ValueError, match=rf"^tracker_from_bone_marker: .*{problem}"):
        check_transform(transform, name="tracker_from_bone_marker")


def test_check_transform_accepts_rigid_and_returns_float64() -> None:
    result = check_transform(np.eye(4, dtype=np.int64))
    assert result.dtype == np.float64
    np.testing.assert_array_equal(result, np.eye(4))
    t = from_rotvec([0.3, 0.2, 0.1], [1.0, 2.0, 3.0])
    t[0, 1] += 1e-8  # rounding-level error is within the default tolerance
    np.testing.assert_array_equal(check_transform(t), t)
    with pytest.raises(ValueError, match="carm_marker_from_xray: rotation not orthonormal"):
        check_transform(t, name="carm_marker_from_xray", atol=1e-10)


# --- pose comparison -------------------------------------------------------------------------


@pytest.mark.parametrize("angle_rad", [0.0, 1e-9, 1e-4, 0.5, np.pi / 2, 3.0])
def test_rotation_angle_between_known_angle(angle_rad) -> None:
    a_from_b = from_rotvec([0.3, -0.2, 0.1], [1.0, 2.0, 3.0])
    b_from_c = make_transform(rot_z(angle_rad), [3.0, 4.0, 0.0])
    a_from_c = a_from_b @ b_from_c
    assert rotation_angle_between(a_from_b, a_from_c) == pytest.approx(
        angle_rad, rel=1e-6, abs=1e-12
    )
    assert rotation_angle_between(a_from_c, a_from_b) == pytest.approx(
        angle_rad, rel=1e-6, abs=1e-12
    )
    assert translation_distance(a_from_b, a_from_c) == pytest.approx(5.0, rel=1e-12)


@PROPERTY
@given(transforms, transforms, transforms)
def test_pose_differences_invariant_under_common_frame_change(x_from_a, a_from_b, a_from_c) -> None:
    angle = rotation_angle_between(a_from_b, a_from_c)
    distance = translation_distance(a_from_b, a_from_c)
    assert 0.0 <= angle <= np.pi
    moved_angle = rotation_angle_between(x_from_a @ a_from_b, x_from_a @ a_from_c)
    moved_distance = translation_distance(x_from_a @ a_from_b, x_from_a @ a_from_c)
    assert moved_angle == pytest.approx(angle, abs=1e-7)
    assert moved_distance == pytest.approx(distance, abs=1e-9)
    assert rotation_angle_between(a_from_b, a_from_b) == pytest.approx(0.0, abs=1e-7)
