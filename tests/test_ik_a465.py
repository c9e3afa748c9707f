"""Closed-form IK of the CRS A465 against the DH forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from visway._kernels import (
    A465_IK_NOT_CLEAN,
    _a465_wrap,
    a465_ik_kernel,
    transform_is_clean,
)
from visway.errors import (
    InvalidInputError,
    InvalidRotationError,
    ShapeError,
    UnreachablePoseError,
)
from visway.geometry import as_transform
from visway.kinematics.dh import A465_DH, dh_forward, dh_link_transform
from visway.kinematics.ik_a465 import (
    _KERNEL_PARAMS,
    A465_IK_TOLERANCE,
    A465_REACH,
    _flange_pose,
    _is_clean_transform,
    _wrap,
    a465_ik,
    a465_ik_reference,
)

D1 = A465_DH[0].d
A2 = A465_DH[1].a
D4 = A465_DH[3].d
D6 = A465_DH[5].d

angle = st.floats(min_value=-math.pi, max_value=math.pi, exclude_min=True, exclude_max=True)
joints = st.tuples(angle, angle, angle, angle, angle, angle).map(np.array)

GENERIC = [
    np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
    np.array([-2.5, 1.1, -0.7, 2.9, -1.3, -0.4]),
    np.array([1.7, -0.9, 2.2, -1.6, 2.4, 3.0]),
]


def fk(q: np.ndarray) -> np.ndarray:
    return dh_forward(A465_DH, np.asarray(q, dtype=np.float64))


def pose_error(q: np.ndarray, target: np.ndarray) -> float:
    return float(np.abs(fk(q) - target).max())


def joint_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Max abs joint difference modulo 2 pi [rad]."""
    diff = np.remainder(np.asarray(a) - np.asarray(b) + np.pi, 2 * np.pi) - np.pi
    return float(np.abs(diff).max())


def wrist_centre(target: np.ndarray) -> np.ndarray:
    return target[:3, 3] - D6 * target[:3, 2]


def assert_valid(solutions: np.ndarray, target: np.ndarray) -> None:
    assert solutions.dtype == np.float64
    assert solutions.ndim == 2 and solutions.shape[1] == 6
    assert 1 <= solutions.shape[0] <= 8
    assert np.all(np.isfinite(solutions))
    assert np.all(solutions > -np.pi) and np.all(solutions <= np.pi)
    for q in solutions:
        assert pose_error(q, target) <= A465_IK_TOLERANCE
    for i in range(len(solutions)):
        for j in range(i):
            assert joint_distance(solutions[i], solutions[j]) > 1e-9


# ----------------------------------------------------------------------- properties
@settings(max_examples=100, deadline=None)
@given(joints)
def test_closed_form_check_matches_dh_forward(q: np.ndarray) -> None:
    got = np.array(_flange_pose(tuple(float(v) for v in q))).reshape(3, 4)
    assert np.abs(got - fk(q)[:3]).max() < 1e-14


@settings(max_examples=200, deadline=None)
@given(joints)
def test_solutions_reproduce_pose_and_contain_input(q: np.ndarray) -> None:
    target = fk(q)
    centre = wrist_centre(target)
    assume(abs(math.sin(q[4])) > 1e-3)
    assume(math.hypot(centre[0], centre[1]) > 1e-3)
    assume(abs(math.sin(q[2])) > 1e-3)
    solutions = a465_ik(target)
    assert solutions.shape == (8, 6)
    assert_valid(solutions, target)
    assert min(joint_distance(s, q) for s in solutions) < 1e-7


@pytest.mark.parametrize("q", GENERIC)
def test_generic_pose_has_eight_distinct_solutions(q: np.ndarray) -> None:
    target = fk(q)
    solutions = a465_ik(target)
    assert solutions.shape == (8, 6)
    assert_valid(solutions, target)
    gaps = [joint_distance(solutions[i], solutions[j]) for i in range(8) for j in range(i)]
    assert min(gaps) > 1e-3


@pytest.mark.parametrize("q", GENERIC)
def test_solution_order(q: np.ndarray) -> None:
    target = fk(q)
    solutions = a465_ik(target)
    centre = wrist_centre(target)
    q1 = math.atan2(centre[1], centre[0])
    # Shoulder branch: rows 0-3 at q1, rows 4-7 at q1 + pi.
    for row in solutions[:4]:
        assert joint_distance(row[:1], [q1]) < 1e-12
    for row in solutions[4:]:
        assert joint_distance(row[:1], [q1 + np.pi]) < 1e-12
    # Wrist: odd rows are the flip of the row before, which has q5 >= 0.
    for plain, flipped in zip(solutions[::2], solutions[1::2], strict=True):
        assert plain[4] >= 0.0
        assert joint_distance(plain[:3], flipped[:3]) == 0.0
        expected = [plain[3] + np.pi, -plain[4], plain[5] + np.pi]
        assert joint_distance(flipped[3:], expected) < 1e-12
    # Elbow: rows 0, 1, 4, 5 have the elbow above the shoulder-wrist line.
    shoulder = np.array([0.0, 0.0, D1])
    forward = np.array([math.cos(q1), math.sin(q1), 0.0])
    to_wrist = centre - shoulder
    w_r, w_z = to_wrist @ forward, to_wrist[2]
    for index, row in enumerate(solutions):
        elbow = (dh_link_transform(A465_DH[0], row[0]) @ dh_link_transform(A465_DH[1], row[1]))[
            :3, 3
        ] - shoulder
        side = w_r * elbow[2] - w_z * (elbow @ forward)
        if index in (0, 1, 4, 5):
            assert side > 0.0
        else:
            assert side < 0.0
    assert np.all(solutions[[0, 1], 2] >= 0.0) and np.all(solutions[[4, 5], 2] <= 0.0)


# ----------------------------------------------------------------------- singular cases
@pytest.mark.parametrize("q5", [0.0, np.pi])
def test_wrist_singular(q5: float) -> None:
    q = np.array([0.3, 0.4, 0.5, 0.7, q5, -0.2])
    target = fk(q)
    solutions = a465_ik(target)
    assert solutions.shape == (8, 6)
    assert_valid(solutions, target)
    assert set(np.round(np.abs(solutions[:, 3]), 12)) == {0.0, round(np.pi, 12)}
    # The input's arm and its free wrist combination are among the solutions.
    same_arm = [s for s in solutions if joint_distance(s[:3], q[:3]) < 1e-9]
    assert len(same_arm) == 2
    combo = (lambda s: s[3] + s[5]) if q5 == 0.0 else (lambda s: s[3] - s[5])
    for s in same_arm:
        assert joint_distance([combo(s)], [combo(q)]) < 1e-9


def test_zero_pose_is_stretched_on_axis_and_wrist_singular() -> None:
    target = fk(np.zeros(6))
    assert target[2, 3] == pytest.approx(D1 + A2 + D4 + D6)
    solutions = a465_ik(target)
    assert solutions.shape == (4, 6)
    assert_valid(solutions, target)
    assert joint_distance(solutions[0], np.zeros(6)) < 1e-12
    assert sorted(solutions[:, 0]) == [0.0, 0.0, np.pi, np.pi]


def test_stretched_elbow_off_axis() -> None:
    q = np.array([0.2, 0.5, 0.0, 0.3, 0.4, 0.5])
    target = fk(q)
    solutions = a465_ik(target)
    assert solutions.shape == (4, 6)
    assert_valid(solutions, target)
    assert np.all(np.abs(solutions[:, 2]) < 1e-12)
    assert min(joint_distance(s, q) for s in solutions) < 1e-9


def test_folded_elbow() -> None:
    q = np.array([0.2, 0.5, np.pi, 0.3, 0.4, 0.5])
    target = fk(q)
    assert np.linalg.norm(wrist_centre(target) - [0, 0, D1]) == pytest.approx(A465_REACH[0])
    solutions = a465_ik(target)
    assert solutions.shape == (4, 6)
    assert_valid(solutions, target)
    assert min(joint_distance(s, q) for s in solutions) < 1e-9


def test_wrist_centre_on_joint1_axis() -> None:
    q2 = 0.4
    q3 = -math.asin(A2 * math.sin(q2) / D4) - q2  # a2 s2 + d4 s23 = 0
    q = np.array([1.2, q2, q3, 0.3, 0.8, -0.6])
    target = fk(q)
    assert math.hypot(*wrist_centre(target)[:2]) < 1e-12
    solutions = a465_ik(target)
    assert solutions.shape == (8, 6)
    assert_valid(solutions, target)
    assert np.all(solutions[:4, 0] == 0.0) and np.all(solutions[4:, 0] == np.pi)


def test_reach_boundary_within_tolerance_is_accepted() -> None:
    target = fk(np.array([0.2, 0.5, 0.0, 0.3, 0.4, 0.5]))
    centre = wrist_centre(target) - [0.0, 0.0, D1]
    target[:3, 3] += 1e-12 * centre / np.linalg.norm(centre)  # just beyond full stretch
    solutions = a465_ik(target)
    assert solutions.shape == (4, 6)
    assert_valid(solutions, target)


# ----------------------------------------------------------------------- errors and inputs
@pytest.mark.parametrize(
    ("centre", "distance"),
    [([0.0, 0.0, D1 + 0.7], 0.7), ([0.01, 0.0, D1], 0.01), ([0.5, 0.4, D1 + 0.1], None)],
)
def test_unreachable_pose_raises(centre: list[float], distance: float | None) -> None:
    target = np.eye(4)
    target[:3, 3] = np.array(centre) + np.array([0.0, 0.0, D6])  # flange z is base z
    expected = distance if distance is not None else math.hypot(0.5, 0.4, 0.1)
    with pytest.raises(UnreachablePoseError, match="reachable range") as info:
        a465_ik(target)
    assert info.value.received == pytest.approx(expected)
    assert info.value.expected == pytest.approx((abs(A2 - D4), A2 + D4))
    assert f"{expected:.6g}" in str(info.value)


@pytest.mark.parametrize(
    ("value", "error"),
    [
        (np.eye(3), ShapeError),
        (np.zeros(16), ShapeError),
        (np.diag([2.0, 1.0, 1.0, 1.0]), InvalidRotationError),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), InvalidRotationError),
        (np.full((4, 4), np.nan), InvalidInputError),
        ([["a"] * 4] * 4, InvalidInputError),
    ],
)
def test_invalid_input_raises(value: object, error: type[Exception]) -> None:
    with pytest.raises(error):
        a465_ik(value)  # type: ignore[arg-type]


def test_bad_last_row_raises() -> None:
    target = fk(GENERIC[0])
    target[3, 0] = 0.5
    with pytest.raises(InvalidInputError, match="last row"):
        a465_ik(target)


def test_other_input_forms_agree() -> None:
    target = fk(GENERIC[1])
    reference = a465_ik(target)
    np.testing.assert_allclose(a465_ik(target.tolist()), reference, atol=1e-12)
    np.testing.assert_allclose(a465_ik(pin.SE3(target)), reference, atol=1e-12)
    np.testing.assert_allclose(a465_ik(target.astype(np.float32)), reference, atol=1e-5)


def test_nearly_orthonormal_rotation_is_repaired() -> None:
    target = fk(GENERIC[2])
    noisy = target.copy()
    noisy[:3, :3] += 1e-8 * np.arange(9.0).reshape(3, 3)
    solutions = a465_ik(noisy)
    assert solutions.shape == (8, 6)
    assert_valid(solutions, as_transform(noisy, "noisy"))
    assert min(joint_distance(s, GENERIC[2]) for s in solutions) < 1e-6


# ----------------------------------------------------------------------- kernel vs reference
def on_axis_joints(q1: float = 1.2, q5: float = 0.8) -> np.ndarray:
    q2 = 0.4
    q3 = -math.asin(A2 * math.sin(q2) / D4) - q2  # a2 s2 + d4 s23 = 0
    return np.array([q1, q2, q3, 0.3, q5, -0.6])


SINGULAR = {
    "q=0": np.zeros(6),
    "q5=0": np.array([0.3, 0.4, 0.5, 0.7, 0.0, -0.2]),
    "q5=pi": np.array([0.3, 0.4, 0.5, 0.7, np.pi, -0.2]),
    "stretched": np.array([0.2, 0.5, 0.0, 0.3, 0.4, 0.5]),
    "stretched+q5=0": np.array([0.2, 0.5, 0.0, 0.3, 0.0, 0.5]),
    "folded": np.array([0.2, 0.5, np.pi, 0.3, 0.4, 0.5]),
    "wrist on axis": on_axis_joints(),
    "wrist on axis+q5=0": on_axis_joints(q5=0.0),
    "q1=pi": np.array([np.pi, 0.4, 0.5, np.pi, 0.6, np.pi]),
    "q=-pi/2": np.full(6, -np.pi / 2),
}


def assert_twins(value: object) -> None:
    """a465_ik and a465_ik_reference: the same rows in the same order, or the same error."""
    try:
        reference = a465_ik_reference(value)  # type: ignore[arg-type]
    except UnreachablePoseError as expected:
        with pytest.raises(UnreachablePoseError) as info:
            a465_ik(value)  # type: ignore[arg-type]
        assert str(info.value) == str(expected)
        assert info.value.received == pytest.approx(expected.received, abs=1e-12)
        assert info.value.expected == expected.expected
        return
    got = a465_ik(value)  # type: ignore[arg-type]
    assert got.dtype == np.float64 and got.flags.c_contiguous
    assert got.shape == reference.shape
    # Angles wrapped to (-pi, pi]: compare modulo 2 pi (a 1-ulp difference at pi flips sign).
    assert joint_distance(got, reference) <= 1e-12


@settings(max_examples=300, deadline=None)
@given(joints)
def test_kernel_matches_reference_on_fk_poses(q: np.ndarray) -> None:
    assert_twins(fk(q))


unit = st.floats(min_value=-1.0, max_value=1.0)


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(unit, unit, unit, unit).filter(lambda v: sum(x * x for x in v) > 1e-3),
    st.tuples(unit, unit, unit),
)
def test_kernel_matches_reference_on_random_poses(
    quaternion: tuple[float, float, float, float], position: tuple[float, float, float]
) -> None:
    # Random rotation and a position in a box around the workspace (some out of reach).
    w, x, y, z = np.array(quaternion) / np.linalg.norm(quaternion)
    target = np.eye(4)
    target[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
    target[:3, 3] = np.array(position) * (A2 + D4 + D6) + [0.0, 0.0, D1]
    assert_twins(target)


@pytest.mark.parametrize("q", SINGULAR.values(), ids=SINGULAR.keys())
def test_kernel_matches_reference_on_singular_poses(q: np.ndarray) -> None:
    target = fk(q)
    assert_twins(target)
    assert_valid(a465_ik(target), target)


def test_kernel_matches_reference_at_reach_limits() -> None:
    target = fk(SINGULAR["stretched"])
    centre = wrist_centre(target) - [0.0, 0.0, D1]
    direction = centre / np.linalg.norm(centre)
    for step in (1e-12, -1e-12, 1e-10, 1e-9, -1e-6):
        moved = target.copy()
        moved[:3, 3] += step * direction
        assert_twins(moved)


class SubArray(np.ndarray):
    """An ndarray subclass: not taken by the kernel fast path."""


@pytest.mark.parametrize(
    "make",
    [
        lambda t: t.tolist(),
        lambda t: t.astype(np.float32),
        lambda t: pin.SE3(t),
        lambda t: np.asfortranarray(t),
        lambda t: np.pad(t, 1)[1:5, 1:5],
        lambda t: t.astype(">f8"),
        lambda t: t.view(SubArray),
        lambda t: t + np.r_[np.zeros((3, 4)), [[0.0, 0.0, 0.0, 1e-13]]],
        lambda t: t + np.pad(1e-9 * np.arange(9.0).reshape(3, 3), ((0, 1), (0, 1))),
    ],
    ids=["list", "float32", "SE3", "fortran", "strided", "big-endian", "subclass", "row", "noisy"],
)
def test_kernel_matches_reference_on_other_input_forms(make: object) -> None:
    target = fk(GENERIC[1])
    assert_twins(make(target))  # type: ignore[operator]


def test_read_only_input() -> None:
    target = fk(GENERIC[0])
    target.flags.writeable = False
    assert_twins(target)


@pytest.mark.parametrize(
    "value",
    [
        np.eye(3),
        np.zeros(16),
        np.diag([2.0, 1.0, 1.0, 1.0]),
        np.diag([-1.0, 1.0, 1.0, 1.0]),
        np.full((4, 4), np.nan),
        np.r_[np.zeros((3, 4)), [[0.5, 0.0, 0.0, 1.0]]] + np.eye(4),
        [["a"] * 4] * 4,
    ],
)
def test_reference_raises_like_kernel(value: object) -> None:
    with pytest.raises(Exception) as expected:
        a465_ik_reference(value)  # type: ignore[arg-type]
    with pytest.raises(type(expected.value)) as info:
        a465_ik(value)  # type: ignore[arg-type]
    assert str(info.value) == str(expected.value)


def test_results_are_fresh_arrays() -> None:
    target = fk(GENERIC[2])
    first = a465_ik(target)
    second = a465_ik(target)
    assert not np.shares_memory(first, second)
    first[:] = 0.0
    np.testing.assert_array_equal(second, a465_ik(target))
    four = a465_ik(fk(SINGULAR["stretched"]))
    assert four.shape == (4, 6) and four.flags.c_contiguous


@settings(max_examples=300, deadline=None)
@given(
    joints,
    st.lists(unit, min_size=12, max_size=12),
    st.sampled_from([0.0, 1e-14, 1e-13, 3e-13, 1e-12, 3e-12, 1e-11]),
    st.sampled_from([0.0, 1e-13, -1.0]),
)
def test_kernel_fast_path_check_matches_reference(
    q: np.ndarray, noise: list[float], scale: float, last: float
) -> None:
    # Perturbations around the 1e-12 orthonormality threshold, and of the last row.
    target = fk(q)
    target[:3] += scale * np.array(noise).reshape(3, 4)
    target[3, 3] += last
    clean = _is_clean_transform(target.tolist())
    if scale <= 1e-14 and last == 0.0:
        assert clean
    status = a465_ik_kernel(target, np.empty((8, 6)), _KERNEL_PARAMS, True)
    assert (status == A465_IK_NOT_CLEAN) == (not clean)
    assert transform_is_clean(target, 1e-12) == clean


@pytest.mark.parametrize(
    "bad",
    [np.nan, np.inf, -np.inf],
)
def test_kernel_fast_path_rejects_non_finite(bad: float) -> None:
    target = fk(GENERIC[0])
    for index in np.ndindex(3, 4):
        broken = target.copy()
        broken[index] = bad
        assert not _is_clean_transform(broken.tolist())
        status = a465_ik_kernel(broken, np.empty((8, 6)), _KERNEL_PARAMS, True)
        assert status == A465_IK_NOT_CLEAN
        assert not transform_is_clean(broken, 1e-12)


wrap_angles = st.floats(min_value=-1e6, max_value=1e6) | st.sampled_from(
    [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi, -3 * math.pi]
)


@settings(max_examples=500, deadline=None)
@given(wrap_angles)
def test_kernel_wrap_matches_reference(angle: float) -> None:
    got, expected = _a465_wrap(angle), _wrap(angle)
    assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)
