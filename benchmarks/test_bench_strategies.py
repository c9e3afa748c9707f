"""Issue 12: the search's edge check, and whole plans that need the later strategies."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from benchmarks.common import ROOT, tag
from visway.io.scenario import load_scenario
from visway.planning.edges import EdgeChecker
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.planning.selection import evaluate_candidates
from visway.trajectory import CartesianLinearInterpolator

SCENARIOS = ROOT / "tests" / "scenarios"


def _edge(exp2):  # type: ignore[no-untyped-def]
    task = exp2.task
    checker = task.checker()
    qa = np.ascontiguousarray(task.q_initial)
    qb = qa + 0.05
    return checker, qa, qb


def test_edge_check_kernel(benchmark, exp2):
    checker, qa, qb = _edge(exp2)
    checker.edge_min_margin(qa, qb, 30)
    tag(benchmark, "sampling: edge check (31 samples)", "visway: one kernel call")
    benchmark(checker.edge_min_margin, qa, qb, 30)


def test_edge_check_as_a_candidate(benchmark, exp2):
    """The same motion judged the way evaluate_candidates judges one candidate."""
    task = exp2.task
    checker, qa, qb = _edge(exp2)
    interp = task.interpolator()
    args = (qa, qb[None], task.robot.limits, interp, checker, task.camera.fps)
    evaluate_candidates(*args)
    tag(benchmark, "sampling: edge check (31 samples)", "before: evaluate_candidates, 1 candidate")
    benchmark(evaluate_candidates, *args)


@pytest.mark.parametrize(
    "name",
    [
        "needs_constrained_ibvs_joint_linear",
        "needs_sampling_joint_linear",
        "needs_sampling_cartesian_linear",
    ],
)
def test_whole_plan_of_a_later_strategy(benchmark, name):
    task = load_scenario(SCENARIOS / f"{name}.toml").task
    # warm-up with a long budget: on a cold Numba cache the first call compiles the kernels
    # inside the default 2 s wall-clock budget (the timed rounds use the default options)
    result = plan(task, replace(PlannerOptions(), time_budget_s=120.0))
    tag(
        benchmark,
        f"whole plan, {name}",
        f"visway plan() ({result.strategy})",
        waypoints=result.waypoint_count,
    )
    benchmark.pedantic(plan, (task,), rounds=5, warmup_rounds=1)


def _cartesian_edge(kernel: bool):  # type: ignore[no-untyped-def]
    """A visible cartesian_linear edge of the search and its checker (kernel or Python path)."""
    task = load_scenario(SCENARIOS / "needs_sampling_cartesian_linear.toml").task
    robot = task.robot
    interp = CartesianLinearInterpolator(robot, use_kernel=kernel)
    edges = EdgeChecker(task.checker(), interp, robot.limits, task.camera.fps)
    qa = np.ascontiguousarray(task.q_initial)
    qb = qa + np.array([0.04, -0.03, 0.03, 0.05, -0.04, 0.06])
    assert edges.quick(qa, qb)
    return edges, qa, qb


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_cartesian_edge_check(benchmark, kernel):
    """The search's edge check of a cartesian_linear edge: one kernel, or the Python path.

    Each round checks an edge between two states not seen before (the flange poses and the
    planned motions are kept per state), as in the search.
    """
    edges, qa, qb = _cartesian_edge(kernel)
    step = np.full(6, 1e-7)
    state = {"k": 0}

    def check() -> bool:
        state["k"] += 1
        return edges.quick(qa + state["k"] * step, qb)

    variant = "visway: cartesian_edge_margin kernel" if kernel else "before: tracked in Python"
    tag(benchmark, "sampling: cartesian_linear edge check", variant)
    benchmark(check)


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_joint_sequential_edge_check(benchmark, kernel):
    """The search's edge check of a joint_sequential edge (six single-joint moves).

    The kernel (``_kernels.sequential_edge_min_margin``) against the Python path it replaced
    (``EdgeChecker.path_samples`` and ``states_ok``), on a visible edge of the frozen rounds
    task, so every move is sampled.
    """
    task = load_scenario(SCENARIOS / "rounds_joint_sequential.toml").task
    robot = task.robot
    edges = EdgeChecker(task.checker(), task.interpolator(), robot.limits, task.camera.fps)
    qa = np.ascontiguousarray(task.q_initial)
    qb = qa + np.array([0.03, -0.02, 0.02, 0.04, -0.03, 0.05])
    assert edges.quick(qa, qb)

    def python_path() -> bool:
        samples = edges.path_samples(qa, qb)
        return samples is not None and bool(np.all(edges.states_ok(samples)))

    assert python_path()
    variant = "visway: sequential_edge_min_margin kernel" if kernel else "before: samples in Python"
    tag(benchmark, "sampling: joint_sequential edge check", variant)
    benchmark(edges.quick if kernel else python_path, *((qa, qb) if kernel else ()))
