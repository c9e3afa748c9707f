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
from visway.planning.refine import (
    _PER_LEG,
    _WINDOW,
    _local,
    _removals,
    _scores,
    eliminate_waypoints,
)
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
    assert fewer.shape[0] - 2 <= 5  # measured: 15 -> 3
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


def test_the_leg_scores_order_removals_as_the_whole_plan_penalty_does(
    frozen: tuple[Task, np.ndarray],
) -> None:
    """The twin: the penalty of the plan without each waypoint, one whole plan at a time."""
    task, waypoints = frozen
    edges = _edges(task)
    order, want = edges.sequential_order, edges.floor_px + 3.0
    assert order is not None
    scores = _scores(waypoints, edges, order, want)
    whole = {
        i: edges.checker.path_penalty(np.delete(waypoints, i, axis=0), order, _PER_LEG, want)[0]
        for i in range(1, waypoints.shape[0] - 1)
    }
    assert [i for _s, i in scores] == sorted(whole, key=lambda i: (whole[i], i))
    # the whole plan's penalty is an average over its samples; a leg's over its own
    leg = order.shape[0] * _PER_LEG
    total = [whole[i] * leg * (waypoints.shape[0] - 2) - s * leg for s, i in scores]
    np.testing.assert_allclose(total, total[0], rtol=1e-9, atol=1e-12)
    assert max(abs(s) for s, _i in scores) > 0.0  # not a trivially flat plan


def test_a_removal_is_absorbed_by_its_neighbours_alone(frozen: tuple[Task, np.ndarray]) -> None:
    task, waypoints = frozen
    edges = _edges(task)
    order = edges.sequential_order
    assert order is not None
    absorbed = 0
    for _score, i in _scores(waypoints, edges, order, edges.floor_px + 3.0):
        trial = np.delete(waypoints, i, axis=0)
        out = _local(trial, i, edges, order, clock() + 30.0, 300)
        if out is None:
            continue
        absorbed += 1
        outside = np.ones(trial.shape[0], dtype=bool)
        outside[max(1, i - _WINDOW) : i + _WINDOW] = False
        np.testing.assert_array_equal(out[outside], trial[outside])  # only the window moved
        assert edges.proven_ok(out)
        assert recheck(task, out)
    assert absorbed >= waypoints.shape[0] // 2  # measured: 12 of the 15 removals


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
