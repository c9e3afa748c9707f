"""Closed-form IK of the CRS A465 against the DH forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from visway.dh import A465_DH, dh_forward, dh_link_transform
from visway.errors import (
    InvalidInputError,
    InvalidRotationError,
    ShapeError,
    UnreachablePoseError,
)
from visway.geometry import as_transform
from visway.ik_a465 import A465_IK_TOLERANCE, A465_REACH, _flange_pose, a465_ik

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
