"""Whole plans of the two experiments, warm; candidate scaling."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.baselines import naive_plan_1, naive_plan_2, peer_ik_solver, peer_plan_1
from benchmarks.common import tag
from visway.planning.planner import PlannerOptions, plan
from visway.planning.selection import evaluate_candidates
from visway.trajectory import make_interpolator


@pytest.mark.parametrize("factor", [None, 10.0])
def test_plan_1(benchmark, exp1, factor):
    opts = PlannerOptions(verify_factor=factor)
    plan(exp1.task, opts)
    tag(
        benchmark,
        "experiment 1, whole plan",
        f"visway plan(verify_factor={factor})",
        source=exp1.source,
    )
    benchmark(plan, exp1.task, opts)


def test_plan_1_naive(benchmark, exp1):
    tag(benchmark, "experiment 1, whole plan", "baseline: Pinocchio+NumPy loop")
    benchmark.pedantic(naive_plan_1, (exp1.task,), rounds=20)


def test_plan_1_peer(benchmark, exp1, peer):
    peer_ik_solver()
    peer_plan_1(exp1.task)
    tag(benchmark, "experiment 1, whole plan", "peer: RTB + MVTB")
    benchmark.pedantic(peer_plan_1, (exp1.task,), rounds=5)


@pytest.mark.parametrize("factor", [None, 10.0])
def test_plan_2(benchmark, exp2, factor):
    opts = PlannerOptions(verify_factor=factor)
    result = plan(exp2.task, opts)
    tag(
        benchmark,
        "experiment 2, whole plan",
        f"visway plan(verify_factor={factor})",
        source=exp2.source,
        ibvs_iterations=result.ibvs.iterations,
        waypoints=int(result.waypoints.shape[0]),
    )
    benchmark.pedantic(plan, (exp2.task, opts), rounds=15, warmup_rounds=1)


def test_plan_2_naive(benchmark, exp2):
    tag(benchmark, "experiment 2, whole plan", "baseline: Pinocchio+NumPy loop")
    benchmark.pedantic(naive_plan_2, (exp2.task,), rounds=5)


@pytest.mark.parametrize("count", [1, 2, 4, 8])
def test_candidates_scaling(benchmark, exp2, count):
    """Candidate simulation cost against the number of (in-limit) candidates."""
    task = exp2.task
    robot = task.robot
    sols = robot.ik_solutions(task.pose_chain().flange_in_base_desired)
    ok = [q for q in sols if robot.limits.within(q)]
    sols = np.array([ok[k % len(ok)] for k in range(count)])
    checker = task.checker()
    interp = make_interpolator(task.interpolation, robot)
    args = (task.q_initial, sols, robot.limits, interp, checker, task.camera.fps)
    evaluate_candidates(*args)
    tag(
        benchmark,
        f"scaling: candidates={count}",
        "visway evaluate_candidates",
        per=count,
        unit="candidate",
        candidates=count,
    )
    benchmark(evaluate_candidates, *args)
