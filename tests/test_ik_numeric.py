"""Numeric IK enumeration: against the A465 closed form, on UR5 and Panda, and its API."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from visway.errors import InvalidInputError, UnreachablePoseError
from visway.kinematics.ik_a465 import a465_ik
from visway.kinematics.ik_numeric import NumericIk, NumericIkSolver, halton
from visway.kinematics.robot import Robot
from visway.trajectory import CartesianLinearInterpolator, make_interpolator

pytest.importorskip("example_robot_data")


@pytest.fixture(scope="module")
def a465_numeric(a465: Robot) -> NumericIkSolver:
    return a465.numeric_solver


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_name("ur5")


@pytest.fixture(scope="module")
def panda() -> Robot:
    return Robot.from_name("panda")


def _fk_error(robot: Robot, solutions: np.ndarray, pose: np.ndarray) -> float:
    return max(float(np.abs(robot.flange_pose(q) - pose).max()) for q in solutions)


def test_finds_the_closed_form_solutions_of_1000_a465_poses(
    a465: Robot, a465_numeric: NumericIkSolver
) -> None:
    """The issue's measure: share of the in-limit closed-form solutions found, time per pose."""
    rng = np.random.default_rng(2024)
    a465_numeric(a465.flange_pose(np.zeros(6)))  # compile
    found = total = extra = 0
    for q in rng.uniform(a465.limits.lower, a465.limits.upper, (1000, 6)):
        pose = a465.flange_pose(q)
        closed = a465_ik(pose)
        closed = closed[[a465.limits.within(s) for s in closed]]
        numeric = a465_numeric(pose)
        for s in closed:
            total += 1
            found += bool(np.min(np.max(a465_numeric._gap(numeric, s), axis=1)) < 1e-6)
        for s in numeric:
            extra += bool(np.min(np.max(a465_numeric._gap(closed, s), axis=1)) > 1e-6)
    assert found / total >= 0.99
    assert extra == 0  # every numeric solution is one of the closed form's
    # time per pose: benchmarks/test_bench_numeric.py (about 1.3 ms measured)


def test_solutions_reach_the_pose_inside_the_limits(ur5: Robot, panda: Robot) -> None:
    rng = np.random.default_rng(5)
    for robot in (ur5, panda):
        for _ in range(20):
            q = rng.uniform(np.maximum(robot.limits.lower, -3), np.minimum(robot.limits.upper, 3))
            pose = robot.flange_pose(q)
            sols = robot.ik_solutions(pose)
            assert sols.shape[1] == robot.dof
            assert _fk_error(robot, sols, pose) < 1e-9
            assert robot.limits.within(sols)


def test_ur5_recovers_the_configuration_a_pose_came_from(ur5: Robot) -> None:
    solver = ur5.numeric_solver
    rng = np.random.default_rng(6)
    hits = 0
    for q in rng.uniform(ur5.limits.lower, ur5.limits.upper, (300, 6)):
        sols = solver(ur5.flange_pose(q))
        hits += bool(np.min(np.max(np.abs(sols - q), axis=1)) < 1e-6)
    assert hits >= 297


def test_turn_equivalents_and_deduplication(ur5: Robot) -> None:
    pose = ur5.flange_pose(np.radians([10, -100, 80, -70, -90, 30]))
    plain = NumericIk(turn_equivalents=False).bind(ur5.flange_chain, ur5.limits)(pose)
    assert plain.shape[0] == 8  # the UR's 8 branches
    for i in range(8):
        for j in range(i):
            assert np.max(ur5.numeric_solver._gap(plain[i], plain[j])) > 1e-3
    full = ur5.ik_solutions(pose)
    assert full.shape[0] > plain.shape[0]
    wrapped = np.mod(full + np.pi, 2 * np.pi)
    # every row is a variant (+- 2 pi k) of a branch; all variants are distinct
    assert len({tuple(np.round(r, 6)) for r in full}) == full.shape[0]
    branches = {tuple(np.round(r, 5)) for r in wrapped}
    assert len(branches) == 8
    assert ur5.limits.within(full)


def test_redundant_arm_spreads_along_the_self_motion(panda: Robot) -> None:
    q = np.radians([10, -30, 20, -120, 10, 100, 30])
    pose = panda.flange_pose(q)
    sols = panda.ik_solutions(pose)
    assert 8 <= sols.shape[0] <= 16
    assert _fk_error(panda, sols, pose) < 1e-9
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(sols) for b in sols[:i]]
    assert min(gaps) > 0.05  # distinct points, not one solution found many times
    assert np.ptp(sols[:, 0]) > np.radians(60)  # spread along the self-motion
    few = NumericIk(max_solutions=4).bind(panda.flange_chain, panda.limits)(pose)
    assert few.shape[0] == 4


def test_deterministic_and_seeded(ur5: Robot, panda: Robot) -> None:
    for robot in (ur5, panda):
        q = np.full(robot.dof, 0.3)
        q[3] = -2.0
        pose = robot.flange_pose(q)
        a = NumericIk(seed=3).bind(robot.flange_chain, robot.limits)(pose)
        b = NumericIk(seed=3).bind(robot.flange_chain, robot.limits)(pose)
        np.testing.assert_array_equal(a, b)


def test_unreachable_pose_raises(ur5: Robot) -> None:
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    assert ur5.numeric_solver(far).shape == (0, 6)
    with pytest.raises(UnreachablePoseError):
        ur5.ik_solutions(far)
    with pytest.raises(UnreachablePoseError):
        ur5.ik_nearest(far, np.zeros(6))


def test_nearest_and_hints(ur5: Robot, panda: Robot, a465: Robot) -> None:
    for robot in (ur5, panda, a465):
        q = np.radians([20, -40, 30, -80, 40, 60, 10][: robot.dof])
        if robot is panda:
            q[3] = -2.0
        pose = robot.flange_pose(q)
        near = robot.ik_nearest(pose, q + 0.05)
        assert _fk_error(robot, near[None], pose) < 1e-9
        if robot is panda:  # a nearby point of the self-motion
            assert np.max(np.abs(near - q)) < 0.1
        else:
            np.testing.assert_allclose(near, q, atol=1e-8)
    pose = panda.flange_pose(np.radians([20, -40, 30, -120, 40, 60, 10]))
    hinted = panda.numeric_solver.solve(pose, hints=np.radians([[20, -40, 30, -120, 40, 60, 10]]))
    assert _fk_error(panda, hinted, pose) < 1e-9


def test_cartesian_interpolation_on_a_numeric_robot(ur5: Robot) -> None:
    interpolator = make_interpolator("cartesian_linear", ur5)
    q0 = np.radians([0, -95, 80, -75, -90, 0])
    q1 = ur5.ik_nearest(ur5.flange_pose(q0) @ _shift(0.05, 0.02, -0.03), q0)
    traj = interpolator.sample(np.stack([q0, q1]), ur5.limits, 30.0)
    np.testing.assert_allclose(traj.q[0], q0, atol=1e-9)
    np.testing.assert_allclose(traj.q[-1], q1, atol=1e-6)


class _AllSolutions:
    """Only the enumerating interface of a robot (the tracking before local IK)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        return self.robot.flange_pose(q)

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        return self.robot.ik_solutions(flange_in_base)


@pytest.mark.parametrize(
    ("name", "q0_deg"),
    [("ur5", [0, -95, 80, -75, -90, 0]), ("panda", [20, -40, 30, -120, 40, 60, 10])],
)
def test_cartesian_segment_on_numeric_robots_tracks_locally_and_straight(
    name: str, q0_deg: list[float], ur5: Robot, panda: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    robot = {"ur5": ur5, "panda": panda}[name]
    q0 = np.radians(q0_deg)
    turn = np.eye(4)
    turn[:3, :3] = pin.exp3(np.array([0.1, -0.15, 0.2]))
    q1 = robot.ik_nearest(robot.flange_pose(q0) @ _shift(0.05, 0.02, -0.03) @ turn, q0)
    interpolator = make_interpolator("cartesian_linear", robot)
    assert isinstance(interpolator, CartesianLinearInterpolator) and interpolator.local_ik
    enumerations = []
    enumerate_all = robot.ik_solutions
    monkeypatch.setattr(
        robot, "ik_solutions", lambda pose: enumerations.append(1) or enumerate_all(pose)
    )
    traj = interpolator.sample(np.stack([q0, q1]), robot.limits, 1000.0)
    # tracked by one local solve per step, never by enumerating every solution (speed:
    # benchmarks/test_bench_numeric.py, about 0.03 s against 0.25 s / 30 s enumerating)
    assert not enumerations
    np.testing.assert_array_equal(traj.q[[0, -1]], np.stack([q0, q1]))
    assert traj.t.shape[0] > 30
    p = np.array([robot.flange_pose(q)[:3, 3] for q in traj.q])
    axis = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    rel = p - p[0]
    off_line = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
    assert float(off_line.max()) < 1e-6  # [m] collinear
    assert np.all(np.diff(rel @ axis) > 0.0)  # forward along the line
    assert float(np.max(np.abs(np.diff(traj.q, axis=0)))) < 0.05  # continuous joints


def test_local_tracking_matches_enumeration_on_ur5(ur5: Robot) -> None:
    q0 = np.radians([0, -95, 80, -75, -90, 0])
    q1 = ur5.ik_nearest(ur5.flange_pose(q0) @ _shift(0.1, -0.05, 0.04), q0)
    local = CartesianLinearInterpolator(ur5)
    every = CartesianLinearInterpolator(_AllSolutions(ur5))  # type: ignore[arg-type]
    assert local.local_ik and not every.local_ik
    a = local.sample(np.stack([q0, q1]), ur5.limits, 30.0)
    b = every.sample(np.stack([q0, q1]), ur5.limits, 30.0)
    np.testing.assert_allclose(a.t, b.t, atol=1e-9)
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)


def test_closed_form_robot_keeps_enumerating(a465: Robot) -> None:
    assert not CartesianLinearInterpolator(a465).local_ik


def _shift(x: float, y: float, z: float) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = [x, y, z]
    return out


def test_settings_are_validated(ur5: Robot) -> None:
    for bad in ({"restarts": 0}, {"tolerance": 0.0}, {"sweep": True}, {"max_step": np.nan}):
        with pytest.raises(InvalidInputError):
            NumericIk(**bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="free_joint"):
        NumericIk(free_joint=9).bind(ur5.flange_chain, ur5.limits)


def test_halton_points() -> None:
    points = halton(64, 7, seed=1)
    assert points.shape == (64, 7)
    assert np.all((points >= 0) & (points < 1))
    np.testing.assert_array_equal(points, halton(64, 7, seed=1))
    # low discrepancy: every axis has a point in each eighth of [0, 1)
    for axis in points.T:
        assert len(set((axis * 8).astype(int))) == 8
