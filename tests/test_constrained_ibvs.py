"""Constrained virtual IBVS (issue 12, strategy 3): limits and view kept, QP step, options."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from visway.errors import InvalidInputError, VisWayError
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.constrained_ibvs import (
    RELAXATIONS,
    ConstrainedIbvsOptions,
    constrained_ibvs_step,
    run_constrained_ibvs,
)
from visway.planning.ibvs import (
    IbvsOptions,
    desired_normalised_points,
    ibvs_reference_step,
    interaction_matrix,
    run_ibvs,
)
from visway.planning.task import Task
from visway.testing import random_task
from visway.vision.reference import reference_margins, reference_projection

A465 = Robot.a465()
SEEDS = range(60)  # random A465 tasks; about 40 of them end in joint_limit with the paper's IBVS
SNAP_TOLERANCE_RAD = 0.02  # WaypointOptions.snap_tolerance_rad
NO_BARRIER = ConstrainedIbvsOptions(image_influence_px=1e-6, image_safety_px=0.0)


def _args(task: Task) -> tuple[Any, ...]:
    """The common arguments of run_ibvs / run_constrained_ibvs for a task."""
    xy = desired_normalised_points(task.camera, task.target, task.object_in_camera_desired)
    chain = task.pose_chain()
    return (
        task.robot,
        task.camera,
        task.checker().points_in_base,
        xy,
        chain.camera_in_base_desired,
        task.q_initial,
    )


def _task(seed: int) -> Task:
    return random_task(np.random.default_rng(seed), A465, ["joint_linear"])


@dataclass
class Case:
    seed: int
    task: Task
    reachable: bool  # the goal has an IK solution inside the joint limits
    result: Any


@pytest.fixture(scope="module")
def joint_limit_cases() -> list[Case]:
    """Random tasks where the paper's IBVS leaves the joint limits, run constrained."""
    cases = []
    for seed in SEEDS:
        try:
            task = _task(seed)
            args = _args(task)
        except VisWayError:
            continue  # the random target is not visible in one of the views
        if run_ibvs(*args).outcome != "joint_limit":
            continue
        try:
            sols = A465.ik_solutions(task.pose_chain().flange_in_base_desired)
            reachable = any(A465.limits.within(q) for q in sols)
        except VisWayError:
            reachable = False
        cases.append(Case(seed, task, reachable, run_constrained_ibvs(*args)))
    assert len(cases) >= 30
    return cases


def test_joint_limit_cases_stay_within_the_limits_and_in_view(
    joint_limit_cases: list[Case],
) -> None:
    for case in joint_limit_cases:
        r, task = case.result, case.task
        assert r.damping == "qp"
        assert r.outcome not in ("joint_limit", "target_lost", "diverged"), case.seed
        assert A465.limits.within(r.path), case.seed
        checker = task.checker()
        assert np.all(checker.margins(r.path) >= 0.0), case.seed
        plain = reference_margins(A465, task.camera, checker.points_in_base, r.path)
        assert np.all(plain >= 0.0), case.seed
        np.testing.assert_allclose(r.margin_px, plain, atol=1e-6)
        assert r.path.shape[0] == r.pixel_rms.shape[0] == r.sigma_min.shape[0] == r.iterations + 1
        assert r.relaxation.shape == (r.iterations,)


def test_convergence_rate_on_joint_limit_cases(joint_limit_cases: list[Case]) -> None:
    """Measured on seeds 0-59: 9 of 41 joint-limit cases converge, 9 of the 13 reachable.

    Most joint-limit cases have no in-limit IK solution of the goal at all (the random goal
    is out of reach or only reachable outside the limits): no method converges there. On
    the reachable ones the rest stall with a joint at its limit (the in-limit solution is
    far away, e.g. joint 6 turned the other way round): a local method's limit. Over seeds
    0-299 the figures are 24 of 192 and 24 of 34 (the same at the gain of 1 and of 2).
    """
    converged = [c for c in joint_limit_cases if c.result.converged]
    reachable = [c for c in joint_limit_cases if c.reachable]
    both = [c for c in converged if c.reachable]
    print(
        f"\nconstrained IBVS converges on {len(converged)} of {len(joint_limit_cases)} "
        f"joint-limit cases ({len(both)} of the {len(reachable)} with an in-limit goal); "
        f"{sum(c.result.relaxed_steps for c in joint_limit_cases)} relaxed steps"
    )
    assert len(both) == len(converged)  # converging means reaching an in-limit goal
    assert 2 * len(both) > len(reachable)  # a majority of those that can converge
    for case in converged:  # and the end snaps to that IK solution (waypoints.py)
        sols = A465.ik_solutions(case.task.pose_chain().flange_in_base_desired)
        ends = [np.max(np.abs(q - case.result.path[-1])) for q in sols if A465.limits.within(q)]
        assert min(ends) <= SNAP_TOLERANCE_RAD, case.seed


def test_the_image_barrier_keeps_the_target_where_the_joints_alone_lose_it() -> None:
    """Seed 208: with the joint dampers only the run loses the target; the barrier holds it."""
    task = _task(208)
    args = _args(task)
    free = run_constrained_ibvs(*args, NO_BARRIER)
    assert free.outcome == "target_lost"
    held = run_constrained_ibvs(*args)
    margins = reference_margins(A465, task.camera, args[2], held.path)
    assert 0.0 <= margins.min() < 3.0  # the barrier was reached, and held
    assert A465.limits.within(held.path)


@pytest.mark.parametrize("name", ["ibvs_joint_limit_1", "ibvs_joint_limit_2"])
def test_frozen_tasks_hit_the_limits_with_the_paper_and_converge_constrained(name: str) -> None:
    task = load_scenario(Path(__file__).parent / "scenarios" / f"{name}.toml").task
    args = _args(task)
    assert run_ibvs(*args).outcome == "joint_limit"
    result = run_constrained_ibvs(*args)
    assert result.converged
    assert task.robot.limits.within(result.path)
    assert task.checker().margins(result.path).min() > 0.0


@pytest.mark.parametrize("name", ["ibvs_joint_limit_1", "ibvs_joint_limit_2"])
def test_the_default_servo_takes_half_the_steps_of_a_unit_gain(name: str) -> None:
    """gain 2 with dt 0.01: 2 % of the image error removed per step, so about half the
    iterations of the gain of 1 before (394 and 432 against 790 and 857 here), to the same
    end: the failing runs that come before the search cost half as much too."""
    task = load_scenario(Path(__file__).parent / "scenarios" / f"{name}.toml").task
    args = _args(task)
    assert ConstrainedIbvsOptions().gain == 2.0
    fast = run_constrained_ibvs(*args)
    slow = run_constrained_ibvs(*args, ConstrainedIbvsOptions(gain=1.0))
    assert fast.converged and slow.converged
    assert fast.iterations <= 0.55 * slow.iterations
    assert np.max(np.abs(fast.path[-1] - slow.path[-1])) < SNAP_TOLERANCE_RAD


# ----------------------------------------------------------------------------- the QP step
@dataclass
class Reference:
    dq: np.ndarray  # (n,) the optimal step [rad]
    active: int  # constraints binding at it
    rows: np.ndarray  # (k, n) gradients [px/rad] of the margins with an image-barrier row
    margins: np.ndarray  # (k,) those margins [px]
    keys: list[tuple[int, int]]  # (vertex, border) of each row


def _border_distances(camera: Any, pixels: np.ndarray) -> np.ndarray:
    """(P, 4) distances [px] to the left, right, top and bottom border lines."""
    u, v, m = pixels[:, 0], pixels[:, 1], camera.margin_px
    return np.stack([u - m, camera.width - m - u, v - m, camera.height - m - v], axis=1)


def _reference_step(task: Task, q: np.ndarray, o: ConstrainedIbvsOptions) -> Reference:
    """The step's QP built with Pinocchio and plain loops, solved by SciPy's SLSQP + KKT."""
    robot, cam = task.robot, task.camera
    _, _, points, target, desired, _ = _args(task)
    pixels, depth = (a[0] for a in reference_projection(robot, cam, points, q[None, :]))
    x, y = (pixels[:, 0] - cam.cx) / cam.fx, (pixels[:, 1] - cam.cy) / cam.fy
    L = np.vstack([interaction_matrix(*p) for p in zip(x, y, depth, strict=True)])
    J = robot.camera_jacobian(q)
    LJ = L @ J
    e = (np.stack([x, y], axis=1) - target).reshape(-1)
    P = len(x)
    rms = math.sqrt(
        np.sum(((x - target[:, 0]) * cam.fx) ** 2 + ((y - target[:, 1]) * cam.fy) ** 2) / P
    )
    pose = robot.camera_pose(q)
    rot_err = Rotation.from_matrix(desired[:3, :3].T @ pose[:3, :3]).as_rotvec()
    v_pose = -o.gain * np.concatenate([pose[:3, :3].T @ (pose[:3, 3] - desired[:3, 3]), rot_err])
    w = o.pose_weight * max(0.0, 1.0 - rms / o.pose_blend_px)
    b = -o.gain * o.dt * e
    scale = 1e6  # SLSQP's tolerance is absolute: bring the cost to order 1

    def cost(dq: np.ndarray) -> float:
        r1, r2 = LJ @ dq - b, J @ dq - o.dt * v_pose
        return scale * (r1 @ r1 / P + o.regularisation * dq @ dq + w * r2 @ r2)

    def grad(dq: np.ndarray) -> np.ndarray:
        r1, r2 = LJ @ dq - b, J @ dq - o.dt * v_pose
        return scale * 2 * (LJ.T @ r1 / P + o.regularisation * dq + w * J.T @ r2)

    bounds = []
    for j in range(robot.dof):
        lo, hi = -o.max_joint_step_rad, o.max_joint_step_rad
        d_lo, d_hi = q[j] - robot.limits.lower[j], robot.limits.upper[j] - q[j]
        if d_lo < o.joint_influence_rad:
            lo = max(lo, -o.joint_damper * (d_lo - o.joint_safety_rad))
        if d_hi < o.joint_influence_rad:
            hi = min(hi, o.joint_damper * (d_hi - o.joint_safety_rad))
        bounds.append((lo, hi))
    rows, rhs, margins, keys = [], [], [], []
    goal_pixels = np.stack([cam.fx * target[:, 0] + cam.cx, cam.fy * target[:, 1] + cam.cy], 1)
    now, goal = _border_distances(cam, pixels), _border_distances(cam, goal_pixels)
    for i in range(P):
        du, dv = cam.fx * LJ[2 * i], cam.fy * LJ[2 * i + 1]
        for k, g in enumerate((du, -du, dv, -dv)):
            if now[i, k] < o.image_influence_px:
                safety = min(o.image_safety_px, 0.5 * max(goal[i, k], 0.0))
                rows.append(g)
                rhs.append(-o.image_damper * (now[i, k] - safety))
                margins.append(now[i, k])
                keys.append((i, k))
    G, h = np.array(rows).reshape(-1, robot.dof), np.array(rhs)
    norm = np.linalg.norm(G, axis=1, keepdims=True) if len(h) else 1.0  # conditioning
    Gn, hn = G / norm, h / norm.ravel() if len(h) else h
    constraints = (
        [{"type": "ineq", "fun": lambda dq: Gn @ dq - hn, "jac": lambda dq: Gn}] if len(h) else []
    )
    out = minimize(
        cost,
        np.zeros(robot.dof),
        jac=grad,
        bounds=bounds,
        constraints=constraints,
        method="SLSQP",
        options={"ftol": 1e-16, "maxiter": 1000},
    )
    # SLSQP stops within ~1e-6 of the optimum (it may report a line-search failure there):
    # polish with the exact KKT solve on its active set, then check the KKT conditions.
    n = robot.dof
    A = np.vstack([np.eye(n), -np.eye(n), Gn.reshape(-1, n)])  # A dq >= r
    r = np.concatenate([[lo for lo, _ in bounds], [-hi for _, hi in bounds], hn])
    act = np.flatnonzero(A @ out.x - r < 1e-5)
    Q = 2 * scale * (LJ.T @ LJ / P + o.regularisation * np.eye(n) + w * J.T @ J)
    c = -2 * scale * (LJ.T @ b / P + w * o.dt * J.T @ v_pose)
    kkt = np.block([[Q, -A[act].T], [A[act], np.zeros((len(act), len(act)))]])
    sol = np.linalg.solve(kkt, np.concatenate([-c, r[act]]))
    dq, lam = sol[:n], sol[n:]
    assert np.all(lam >= -1e-9), "SLSQP's active set is not optimal"
    assert np.all(A @ dq - r >= -1e-12), "the polished step is not feasible"
    active = int(np.sum(lam > 1e-9))
    return Reference(dq, active, G, np.array(margins), keys)


def _states() -> list[tuple[str, Task, np.ndarray, ConstrainedIbvsOptions]]:
    """QP steps with binding joint dampers, binding image rows, and the pose term on."""
    tight = ConstrainedIbvsOptions(
        joint_influence_rad=1.5, joint_damper=0.002, image_influence_px=400, image_damper=0.002
    )
    out = []
    seed = 0
    while len(out) < 4:
        seed += 1
        try:
            task = _task(seed)
        except VisWayError:
            continue  # not visible in one of the views
        out.append((f"random-{seed}", task, np.array(task.q_initial), tight))
    task = _task(208)  # the vertex that reached the border without the image barrier
    free = run_constrained_ibvs(*_args(task), NO_BARRIER)
    out.append(("border", task, free.path[-2], ConstrainedIbvsOptions()))
    task = load_scenario("paper_experiment_2").task
    end = run_constrained_ibvs(*_args(task)).path[-1]
    near = end + np.random.default_rng(0).normal(0.0, 2e-4, task.robot.dof)
    out.append(("near-goal", task, near, ConstrainedIbvsOptions()))
    return out


STATES = _states()


@pytest.mark.parametrize(("label", "task", "q", "options"), STATES, ids=[s[0] for s in STATES])
def test_qp_step_matches_a_plain_slsqp_solution(
    label: str, task: Task, q: np.ndarray, options: ConstrainedIbvsOptions
) -> None:
    robot, camera, points, target, desired, _ = _args(task)
    step = constrained_ibvs_step(robot, camera, points, target, desired, q, options)
    assert step.relaxation == 0
    ref = _reference_step(task, q, options)
    assert ref.active > 0 or label == "near-goal"  # constraints bind: the test is not vacuous
    np.testing.assert_allclose(step.dq, ref.dq, atol=1e-6)
    assert step.image_rows == len(ref.keys)
    if ref.keys:  # the barrier's linear margin prediction (finite difference of the projection)
        dq = step.dq / options.gain  # a step of gain 1's size: the rows are the derivative
        pixels, _ = reference_projection(robot, camera, points, (q + dq)[None, :])
        after = _border_distances(camera, pixels[0])[tuple(np.array(ref.keys).T)]
        np.testing.assert_allclose(after, ref.margins + ref.rows @ dq, atol=0.05)


def test_near_the_goal_the_pose_term_is_on() -> None:
    _, task, q, options = STATES[-1]
    args = _args(task)[:5]
    rms = run_constrained_ibvs(*args, q, replace(options, max_iterations=1)).pixel_rms[0]
    assert rms < options.pose_blend_px
    on = constrained_ibvs_step(*args, q, options).dq
    off = constrained_ibvs_step(*args, q, replace(options, pose_weight=0.0)).dq
    assert np.max(np.abs(on - off)) > 1e-9  # the pose term changes the step


def test_unconstrained_step_is_the_papers_step() -> None:
    """With the constraints out of reach and no damping, the QP step is eqs. (9)-(11)
    (at the paper's gain and step: the constrained servo's default gain is twice it)."""
    task = load_scenario("paper_experiment_2").task
    robot, camera, points, target, desired, q = _args(task)
    paper_options = IbvsOptions()
    free = ConstrainedIbvsOptions(
        gain=paper_options.gain,
        dt=paper_options.dt,
        joint_influence_rad=1e-9,
        joint_safety_rad=0.0,
        image_influence_px=1e-9,
        image_safety_px=0.0,
        max_joint_step_rad=3.0,
        regularisation=1e-14,
        pose_weight=0.0,
    )
    step = constrained_ibvs_step(robot, camera, points, target, desired, q, free)
    paper = ibvs_reference_step(robot, points, target, q, paper_options) - q
    np.testing.assert_allclose(step.dq, paper, atol=1e-9)


def test_an_infeasible_barrier_is_relaxed_and_reported() -> None:
    task = _task(208)
    args = _args(task)
    free = run_constrained_ibvs(*args, NO_BARRIER)
    q = free.path[-2]  # a vertex inside the safety distance: the barrier pushes it out
    stuck = ConstrainedIbvsOptions(max_joint_step_rad=1e-9)  # ... with no room to move
    step = constrained_ibvs_step(*args[:5], q, stuck)
    assert RELAXATIONS[step.relaxation] == "image_to_border"
    assert np.max(np.abs(step.dq)) <= 1e-9 + 1e-15


def test_relaxed_steps_are_recorded_in_the_result() -> None:
    task = _task(208)
    args = _args(task)
    free = run_constrained_ibvs(*args, NO_BARRIER)
    start = free.path[-2]
    result = run_constrained_ibvs(
        *args[:5], start, ConstrainedIbvsOptions(max_joint_step_rad=1e-9, stall_window=3)
    )
    assert result.relaxed_steps == result.iterations > 0
    assert result.outcome == "local_minimum"


# ----------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    "kwargs",
    [
        {"gain": 0.0},
        {"dt": -0.01},
        {"max_iterations": 0},
        {"max_iterations": 2.5},
        {"stall_window": True},
        {"tol_px": "small"},
        {"tol_position_m": math.nan},
        {"joint_influence_rad": 0.0},
        {"joint_safety_rad": -0.01},
        {"joint_safety_rad": 0.3, "joint_influence_rad": 0.2},
        {"joint_damper": 0.0},
        {"joint_damper": 1.5},
        {"image_influence_px": 5.0, "image_safety_px": 5.0},
        {"image_safety_px": -1.0},
        {"image_damper": math.inf},
        {"max_joint_step_rad": 0.0},
        {"max_joint_step_rad": 4.0},
        {"regularisation": 0.0},
        {"pose_weight": -1.0},
        {"pose_blend_px": 0.0},
    ],
    ids=str,
)
def test_bad_options_are_refused(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InvalidInputError):
        ConstrainedIbvsOptions(**kwargs)


def test_options_are_normalised_floats() -> None:
    o = ConstrainedIbvsOptions(gain=2, joint_damper=1, image_safety_px=0)
    assert isinstance(o.gain, float) and isinstance(o.joint_damper, float)
    assert o.image_safety_px == 0.0


@pytest.mark.parametrize("seed", range(16))
def test_the_servo_kernels_agree_with_their_plain_twins(seed: int) -> None:
    from visway.planning.constrained_ibvs import _Servo

    task = None
    for trial in range(seed, seed + 16_000, 1000):  # skip tasks whose target is not in view
        try:
            task = _task(trial)
            break
        except VisWayError:
            continue
    assert task is not None
    robot, camera, points, xy, desired, q0 = _args(task)
    servo = _Servo(robot, camera, points, xy, desired, ConstrainedIbvsOptions())
    rng = np.random.default_rng(seed)
    for q in (q0, q0 + rng.normal(0.0, 0.3, q0.shape), q0 + rng.normal(0.0, 1.0, q0.shape)):
        got = servo.measure(q, np.empty((6, robot.dof)))
        L, e, m, J = servo.L.copy(), servo.e.copy(), servo.m.copy(), servo.J.copy()
        R, p, w = servo.R.copy(), servo.p.copy(), servo.pose_w
        want = servo.measure_reference(q, np.empty((6, robot.dof)))
        assert got[2] == want[2]
        assert got[0] == pytest.approx(want[0], rel=1e-9, abs=1e-9)
        assert got[1] == pytest.approx(want[1], rel=1e-9, abs=1e-7)
        np.testing.assert_allclose(L, servo.L, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(e, servo.e, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(m, servo.m, rtol=1e-9, atol=1e-7)
        np.testing.assert_allclose(J, servo.J, atol=1e-9)
        np.testing.assert_allclose(R, servo.R, atol=1e-12)
        np.testing.assert_allclose(p, servo.p, atol=1e-12)
        assert w == pytest.approx(servo.pose_w, abs=1e-9)
        fast, plain = servo.step(q), servo.step_reference(q)  # the QP terms' kernel and twin
        assert (fast.relaxation, fast.image_rows) == (plain.relaxation, plain.image_rows)
        np.testing.assert_allclose(fast.dq, plain.dq, atol=1e-9)
