"""The numeric-IK kernels against plain NumPy/Pinocchio twins written here."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from visway import _kernels
from visway.kinematics.robot import Robot

ROBOT = Robot.a465()
vectors = st.lists(st.floats(-3.2, 3.2), min_size=3, max_size=3)


def _log3_kernel(rotation: np.ndarray) -> np.ndarray:
    e = np.zeros(6)
    _kernels._ik_log3(np.ascontiguousarray(rotation), e)
    return e[3:]


@settings(max_examples=200, deadline=None)
@given(w=vectors)
def test_log3_matches_pinocchio(w: list[float]) -> None:
    rotation = pin.exp3(np.array(w))
    np.testing.assert_allclose(
        pin.exp3(_log3_kernel(rotation)), rotation, atol=1e-9
    )  # same rotation; the vector itself is unique below pi
    if np.linalg.norm(w) < math.pi - 1e-3:
        np.testing.assert_allclose(_log3_kernel(rotation), pin.log3(rotation), atol=1e-9)


def test_log3_near_identity_and_pi() -> None:
    for angle in (0.0, 1e-9, 1e-7, math.pi - 1e-6, math.pi):
        for axis in (np.array([1.0, 0, 0]), np.array([0.3, -0.5, 0.81]) / 1.0)[:2]:
            axis = axis / np.linalg.norm(axis)
            rotation = pin.exp3(angle * axis)
            np.testing.assert_allclose(pin.exp3(_log3_kernel(rotation)), rotation, atol=1e-7)


@settings(max_examples=50, deadline=None)
@given(
    q=st.lists(st.floats(-3, 3), min_size=6, max_size=6),
    dq=st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6),
)
def test_pose_error_matches_numpy(q: list[float], dq: list[float]) -> None:
    current = ROBOT.flange_pose(np.array(q))
    target = ROBOT.flange_pose(np.array(q) + np.array(dq))
    e = np.zeros(6)
    _kernels._ik_pose_error(
        np.ascontiguousarray(current[:3, :3]), np.ascontiguousarray(current[:3, 3]), target, e
    )
    rot = current[:3, :3]
    expected_p = rot.T @ (target[:3, 3] - current[:3, 3])
    np.testing.assert_allclose(e[:3], expected_p, atol=1e-12)
    np.testing.assert_allclose(e[3:], pin.log3(rot.T @ target[:3, :3]), atol=1e-9)


def _distinct_reference(q: np.ndarray, revolute: np.ndarray, tol: float) -> list[int]:
    kept: list[int] = []
    for s in range(q.shape[0]):
        d = np.abs(q[s] - q[kept]) if kept else np.zeros((0, q.shape[1]))
        wrapped = np.minimum(d % (2 * np.pi), 2 * np.pi - d % (2 * np.pi))
        d = np.where(revolute, wrapped, d)
        if not np.any(np.all(d < tol, axis=1)):
            kept.append(s)
    return kept


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_distinct_rows_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    base = rng.uniform(-3, 3, (5, 4))
    rows = base[rng.integers(0, 5, 20)] + rng.choice([0.0, 2 * np.pi, 1e-9, 0.3], (20, 4))
    revolute = np.array([True, True, False, True])
    got = _kernels.ik_distinct_rows(rows, revolute, 1e-6)
    assert got.tolist() == _distinct_reference(rows, revolute, 1e-6)


def _dls_reference(
    robot: Robot,
    target: np.ndarray,
    seed: np.ndarray,
    held: int,
    lower: np.ndarray,
    upper: np.ndarray,
    window: np.ndarray,
    tolerance: float,
    max_iterations: int,
    damping: float,
    max_step: float,
) -> tuple[np.ndarray, float, int]:
    """The kernel's DLS run written with Pinocchio (flange LOCAL Jacobian) and NumPy."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.flange_frame)
    q = seed.copy()
    best, best_k, err, k = np.inf, 0, np.inf, 0
    for k in range(max_iterations + 1):
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
        pose = robot.flange_pose(q)
        rot = pose[:3, :3]
        e = np.concatenate(
            [rot.T @ (target[:3, 3] - pose[:3, 3]), pin.log3(rot.T @ target[:3, :3])]
        )
        ep, er = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        err = max(ep, er)
        if err < tolerance or k == max_iterations:
            break
        if err < 0.999 * best:
            best, best_k = err, k
        elif k - best_k > 12:
            break
        if held >= 0:
            jac[:, held] = 0.0
        lam = damping * (ep**2 + er**2) + 1e-12
        dq = np.linalg.solve(jac.T @ jac + lam * np.eye(q.size), jac.T @ e)
        longest = np.max(np.abs(dq))
        q = q + (max_step / longest if longest > max_step else 1.0) * dq
        q = window + (q - window) % (2 * np.pi)
        q = np.minimum(upper, np.maximum(lower, q))
    return q, float(err), k


def test_dls_runs_match_the_pinocchio_twin() -> None:
    solver = ROBOT.numeric_solver
    chain = ROBOT.flange_chain.kernel_chain()
    rng = np.random.default_rng(11)
    lim = ROBOT.limits
    for trial in range(5):
        target = ROBOT.flange_pose(rng.uniform(lim.lower, lim.upper))
        seeds = rng.uniform(lim.lower, lim.upper, (4, 6))
        held = np.array([-1, -1, 2, -1], dtype=np.int64) if trial % 2 else np.full(4, -1)
        st_ = solver.settings
        params = _kernels.DlsParams(
            solver.lower,
            solver.upper,
            solver.window,
            st_.tolerance,
            st_.max_iterations,
            st_.damping,
            st_.max_step,
        )
        q, err, iters = _kernels.ik_dls_runs(chain, params, target, seeds, held)
        for s in range(4):
            q_ref, err_ref, k_ref = _dls_reference(
                ROBOT,
                target,
                seeds[s],
                int(held[s]),
                solver.lower,
                solver.upper,
                solver.window,
                st_.tolerance,
                st_.max_iterations,
                st_.damping,
                st_.max_step,
            )
            assert iters[s] == k_ref
            np.testing.assert_allclose(q[s], q_ref, atol=1e-8)
            assert abs(err[s] - err_ref) < 1e-9
