"""Fewer waypoints by continuation (issue 12): remove waypoints, let the others absorb them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from visway.io.scenario import load_scenario
from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.planning.refine import _removals, eliminate_waypoints
from visway.planning.sampling import SamplingOptions
from visway.planning.task import Task
from visway.testing import recheck

FROZEN = Path(__file__).resolve().parent / "scenarios" / "eliminate_joint_sequential.toml"


def _edges(task: Task) -> EdgeChecker:
    return EdgeChecker(task.checker(), task.interpolator(), task.robot.limits, task.camera.fps)


@pytest.fixture(scope="module")
def frozen() -> tuple[Task, np.ndarray]:
    task = load_scenario(FROZEN).task
    # the plan without any waypoint optimisation (budget far above what the task needs) and
    # without the joint-by-joint rounds (which find a sparser plan: see the last test)
    off = plan(
        task,
        PlannerOptions(
            time_budget_s=60.0, sampling=SamplingOptions(optimise_time_s=0.0, rounds_depth=0)
        ),
    )
    return task, off.waypoints


def test_elimination_brings_a_long_joint_sequential_plan_down(
    frozen: tuple[Task, np.ndarray],
) -> None:
    task, waypoints = frozen
    assert waypoints.shape[0] - 2 >= 10
    fewer = eliminate_waypoints(waypoints, _edges(task), clock() + 60.0)
    assert fewer is not None
    assert fewer.shape[0] - 2 <= 5  # measured: 14 -> 4
    np.testing.assert_array_equal(fewer[0], waypoints[0])
    np.testing.assert_array_equal(fewer[-1], waypoints[-1])
    limits = task.robot.limits
    assert np.all(fewer >= limits.lower) and np.all(fewer <= limits.upper)
    assert _edges(task).proven_ok(fewer)
    assert recheck(task, fewer)  # the independent re-check: reference FK, 10x the frame rate


def test_the_planner_uses_elimination_and_reports_it(frozen: tuple[Task, np.ndarray]) -> None:
    task, waypoints = frozen
    on = plan(
        task,
        PlannerOptions(
            time_budget_s=60.0, sampling=SamplingOptions(optimise_time_s=30.0, rounds_depth=0)
        ),
    )
    assert on.waypoint_count - 2 <= 5
    assert on.extra["optimised_from"] == waypoints.shape[0] - 2
    assert on.margin is not None and on.margin.visible and on.margin.proven
    assert on.verification is not None and on.verification.passed


def test_elimination_at_the_deadline_returns_nothing_or_a_proven_plan(
    frozen: tuple[Task, np.ndarray],
) -> None:
    task, waypoints = frozen
    edges = _edges(task)
    assert eliminate_waypoints(waypoints, edges, clock() - 1.0) is None
    for budget in (0.05, 0.2):
        fewer = eliminate_waypoints(waypoints, edges, clock() + budget)
        assert fewer is None or (fewer.shape[0] < waypoints.shape[0] and edges.proven_ok(fewer))


def test_a_needed_waypoint_is_kept() -> None:
    """A task whose direct move loses the target: elimination never removes every waypoint."""
    task = load_scenario(FROZEN.parent / "needs_sampling_joint_linear.toml").task
    edges = _edges(task)
    result = plan(task, PlannerOptions(time_budget_s=60.0))
    assert result.waypoint_count >= 3
    assert not edges.proven_ok(result.waypoints[[0, -1]])
    fewer = eliminate_waypoints(result.waypoints, edges, clock() + 5.0)
    assert fewer is None or (3 <= fewer.shape[0] < result.waypoint_count)
    assert fewer is None or recheck(task, fewer)


def test_removals_batch_half_of_the_non_neighbouring_best_then_singles() -> None:
    scores = [(0.0, 3), (0.1, 4), (0.2, 1), (0.3, 6), (0.4, 2), (0.5, 5)]
    trials = _removals(scores, 6)
    assert trials[0] == [3, 1, 6]  # 4, 2 and 5 neighbour a chosen one; half of 6 is 3
    assert trials[1:] == [[3], [4], [1], [6], [2], [5]]
    assert _removals(scores[:3], 3) == [[3], [4], [1]]


def test_the_joint_by_joint_rounds_beat_elimination_on_it(frozen: tuple[Task, np.ndarray]) -> None:
    """With the defaults, the search for a sparser plan than the IBVS one finds rounds."""
    task, waypoints = frozen
    result = plan(task, PlannerOptions(time_budget_s=60.0))
    assert result.strategy == "sampling" and result.extra["search"] == "joint_rounds"
    assert waypoints.shape[0] - 2 >= 10
    assert result.waypoint_count - 2 <= 3  # measured: 2
    assert result.margin is not None and result.margin.visible and result.margin.proven
    assert recheck(task, result.waypoints)
