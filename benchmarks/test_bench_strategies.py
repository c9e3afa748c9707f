"""Issue 12: the search's edge check, and whole plans that need the later strategies."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.common import ROOT, tag
from visway.io.scenario import load_scenario
from visway.planning.planner import plan
from visway.planning.selection import evaluate_candidates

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
    "name", ["needs_constrained_ibvs_joint_linear", "needs_sampling_joint_linear"]
)
def test_whole_plan_of_a_later_strategy(benchmark, name):
    task = load_scenario(SCENARIOS / f"{name}.toml").task
    result = plan(task)
    tag(
        benchmark,
        f"whole plan, {name}",
        f"visway plan() ({result.strategy})",
        waypoints=result.waypoint_count,
    )
    benchmark.pedantic(plan, (task,), rounds=5, warmup_rounds=1)
