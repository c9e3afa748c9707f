"""Fewer waypoints by moving them (issue 12): the path-score kernel and the optimiser."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visway.cli.report import plan_summary
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.planning.refine import optimise_waypoints
from visway.planning.sampling import SamplingOptions
from visway.testing import make_task

HERE = Path(__file__).resolve().parent
FROZEN = HERE / "scenarios" / "optimised_joint_sequential.toml"
ROBOT = Robot.a465()


def _edges(interpolation: str) -> EdgeChecker:
    task = make_task(robot=ROBOT, interpolation=interpolation)
    return EdgeChecker(task.checker(), task.interpolator(), ROBOT.limits, task.camera.fps)


def test_moving_the_waypoints_finds_a_sparser_proven_plan(tmp_path: Path) -> None:
    task = load_scenario(FROZEN).task
    # budgets far above what the task needs, so a loaded machine cannot cut a stage short
    off = plan(
        task, PlannerOptions(time_budget_s=60.0, sampling=SamplingOptions(optimise_time_s=0.0))
    )
    on = plan(
        task, PlannerOptions(time_budget_s=60.0, sampling=SamplingOptions(optimise_time_s=30.0))
    )
    assert off.waypoint_count - 2 > 2
    assert on.waypoint_count < off.waypoint_count
    assert on.extra["optimised_from"] > on.waypoint_count - 2
    assert on.margin is not None and on.margin.visible and on.margin.proven
    assert on.verification is not None and on.verification.passed
    written = write_plan(tmp_path / "plan.json", on, task)
    assert check_plan(load_plan_file(written)).passed
    record = json.loads(written.read_text(encoding="utf-8"))["planning"]
    assert record["optimised_from"] == on.extra["optimised_from"]
    assert "waypoints moved" in plan_summary(on)


def test_the_optimiser_returns_only_proven_waypoints_or_none() -> None:
    task = load_scenario(FROZEN).task
    edges = EdgeChecker(task.checker(), task.interpolator(), ROBOT.limits, task.camera.fps)
    result = plan(
        task, PlannerOptions(time_budget_s=60.0, sampling=SamplingOptions(optimise_time_s=0.0))
    )
    found = optimise_waypoints([result.waypoints], edges, clock() + 60.0, 5)
    assert found is not None
    assert found.shape[0] - 2 < 5
    np.testing.assert_array_equal(found[0], result.waypoints[0])
    np.testing.assert_array_equal(found[-1], result.waypoints[-1])
    assert edges.proven_ok(found)
    # an expired deadline gives nothing, never an unproven plan
    assert optimise_waypoints([result.waypoints], edges, clock() - 1.0, 5) is None
    # a path the score does not model (Cartesian) is left alone
    cart = _edges("cartesian_linear")
    assert optimise_waypoints([result.waypoints], cart, clock() + 1.0, 5) is None


def _penalty_reference(
    edges: EdgeChecker,
    wp: np.ndarray,
    order: np.ndarray,
    per_leg: int,
    want: float,
    tau: float,
    depth_safe: float,
) -> float:
    """Plain Pinocchio + NumPy twin of ``_kernels.path_penalty``'s value."""
    robot, cam = ROBOT, edges.checker.camera
    n = wp.shape[1]
    rank = np.empty(n, dtype=int)
    rank[order] = np.arange(order.shape[0]) if order.shape[0] else 0
    legs = n if order.shape[0] else 1

    def hinge(x: np.ndarray, t: float) -> np.ndarray:
        return np.where(x <= 0, 0.0, np.where(x < t, x * x / (2 * t), x - t / 2))

    total, count = 0.0, 0
    for a, b in itertools.pairwise(wp):
        for leg in range(legs):
            for k in range(1, per_leg + 1):
                s = k / per_leg
                if order.shape[0]:
                    q = np.where(rank == leg, a + s * (b - a), np.where(rank < leg, b, a))
                else:
                    q = a + s * (b - a)
                pose = robot.camera_pose(q)
                pc = (edges.checker.points_in_base - pose[:3, 3]) @ pose[:3, :3]
                z = np.maximum(pc[:, 2], depth_safe)
                u = cam.fx * pc[:, 0] / z + cam.cx
                v = cam.fy * pc[:, 1] / z + cam.cy
                m = cam.margin_px
                d = np.stack([u - m, cam.width - m - u, v - m, cam.height - m - v])
                total += float(hinge(want - d, tau).sum())
                total += float(cam.fx * hinge(depth_safe - pc[:, 2], tau / cam.fx).sum())
                count += 1
    return total / count


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), sequential=st.booleans(), spread=st.floats(0.05, 1.5))
def test_the_path_penalty_kernel_agrees_with_its_twin_and_finite_differences(
    seed: int, sequential: bool, spread: float
) -> None:
    edges = _edges("joint_sequential" if sequential else "joint_linear")
    order = edges.sequential_order
    order_arr = np.empty(0, dtype=np.int64) if order is None else order
    rng = np.random.default_rng(seed)
    start = make_task(robot=ROBOT).q_initial
    wp = start + rng.normal(0.0, spread, (3, start.shape[0]))
    wp[0] = start
    value, grad = edges.checker.path_penalty(wp, order_arr, 6, 20.0)
    assert value >= 0.0
    assert value == pytest.approx(
        _penalty_reference(edges, wp, order_arr, 6, 20.0, 5.0, 0.05), rel=1e-9, abs=1e-9
    )
    eps = 1e-6
    numeric = np.zeros_like(wp)
    for h in range(wp.shape[0]):
        for i in range(wp.shape[1]):
            up, down = wp.copy(), wp.copy()
            up[h, i] += eps
            down[h, i] -= eps
            numeric[h, i] = (
                edges.checker.path_penalty(up, order_arr, 6, 20.0)[0]
                - edges.checker.path_penalty(down, order_arr, 6, 20.0)[0]
            ) / (2 * eps)
    scale = max(1.0, float(np.abs(numeric).max()))
    np.testing.assert_allclose(grad, numeric, atol=1e-4 * scale)


def test_the_strategy_times_script_runs() -> None:
    import subprocess
    import sys

    root = HERE.parent
    out = subprocess.run(
        [sys.executable, str(root / "scripts" / "strategy_times.py"), "--count", "4"],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    assert "| interpolations | strategy | plans | median [ms] | p95 [ms] |" in out.stdout
