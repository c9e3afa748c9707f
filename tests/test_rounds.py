"""Rounds of single-joint moves (issue 12): the search for joint-by-joint controllers."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visway.errors import InvalidInputError, NoVisiblePlanError
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario
from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.planning.rounds import joint_window, rounds_search, window_reference
from visway.planning.sampling import SamplingOptions
from visway.planning.task import Task
from visway.typing import FloatArray

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "rounds_joint_sequential.toml"


@pytest.fixture(scope="module")
def task() -> Task:
    return load_scenario(SCENARIO).task


def _edges(task: Task) -> EdgeChecker:
    return EdgeChecker(task.checker(), task.interpolator(), task.robot.limits, task.camera.fps)


def _goals(task: Task) -> FloatArray:
    lim = task.robot.limits
    sols = task.robot.ik_solutions(task.pose_chain().flange_in_base_desired)
    return np.array([g for g in sols if lim.within(g[None])])


def _window_reference(edges: EdgeChecker, q: FloatArray, joint: int) -> tuple[float, float]:
    """The window by walking the grid one value at a time (plain loop, states_ok)."""
    step = edges.step_rad
    ends = []
    for sign in (-1.0, 1.0):
        k = 0
        while True:
            trial = q.copy()
            trial[joint] = q[joint] + sign * (k + 1) * step
            if not edges.state_ok(trial):
                break
            k += 1
        ends.append(q[joint] + sign * k * step)
    return ends[0], ends[1]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 5))
def test_joint_window_kernel_matches_its_twin_and_a_plain_walk(seed: int, joint: int) -> None:
    task = load_scenario(SCENARIO).task
    edges = _edges(task)
    rng = np.random.default_rng(seed)
    goals = _goals(task)
    # states near the start, the goal and between them: inside the limits, mostly in view
    base = [task.q_initial, *goals]
    q = base[seed % len(base)] + rng.normal(0.0, 0.05, task.robot.dof)
    q = np.clip(q, task.robot.limits.lower, task.robot.limits.upper)
    low, high = joint_window(edges, q, joint)  # the kernel
    ref_low, ref_high = _window_reference(edges, q, joint)
    assert math.isclose(low, ref_low, abs_tol=1e-12)
    assert math.isclose(high, ref_high, abs_tol=1e-12)
    assert low <= q[joint] <= high
    # the chunked twin through the checker's margins: the same grid, bit for bit
    assert window_reference(edges, q, joint) == (low, high)


def _python_quick(edges: EdgeChecker, qa: FloatArray, qb: FloatArray) -> tuple[bool, float]:
    """The polyline's verdict and smallest margin in Python: path_samples and states_ok."""
    samples = edges.path_samples(qa, qb)
    assert samples is not None
    lim = edges.limits
    inside = bool(np.all((samples >= lim.lower) & (samples <= lim.upper)))
    return bool(np.all(edges.states_ok(samples))), float(
        edges.checker.margins(samples).min()
    ) if inside else -math.inf


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.3), st.booleans())
def test_sequential_edge_kernel_matches_the_sampled_polyline(
    seed: int, spread: float, off_limits: bool
) -> None:
    task = load_scenario(SCENARIO).task
    edges = _edges(task)
    rng = np.random.default_rng(seed)
    goals = _goals(task)
    lim = task.robot.limits
    base = [task.q_initial, *goals]
    qa = base[seed % len(base)] + rng.normal(0.0, 0.03, task.robot.dof)
    start = qa if seed % 2 else base[(seed // 7) % len(base)]  # near qa: often in view
    qb = start + rng.normal(0.0, spread + 1e-3, task.robot.dof)
    qa = np.clip(qa, lim.lower, lim.upper)
    if not off_limits:
        qb = np.clip(qb, lim.lower, lim.upper)
    if seed % 3 == 0:  # some joints do not move
        keep = rng.random(task.robot.dof) < 0.4
        qb[keep] = qa[keep]
    order = edges.sequential_order
    assert order is not None
    low = edges.checker.sequential_edge_min_margin(
        qa, qb, order, edges.step_rad, (lim.lower, lim.upper), edges.floor_px
    )
    assert low is not None
    verdict, ref_low = _python_quick(edges, qa, qb)
    assert (low >= edges.floor_px) == verdict
    assert edges.quick(qa, qb) == verdict
    if verdict:  # every move was sampled: the same smallest margin, bit for bit
        assert low == ref_low
    else:
        assert low < edges.floor_px or math.isnan(low)


def test_rounds_find_a_proven_path_that_the_other_searches_miss(task: Task) -> None:
    edges = _edges(task)
    goals = _goals(task)
    found = rounds_search(task.q_initial, goals, edges, clock() + 60.0, seed=0)
    assert found is not None
    path, goal = found
    np.testing.assert_array_equal(path[0], task.q_initial)
    np.testing.assert_array_equal(path[-1], goals[goal])
    assert 3 <= path.shape[0] <= 2 + 2 * SamplingOptions().rounds_depth
    assert edges.proven_ok(path)
    again = rounds_search(task.q_initial, goals, edges, clock() + 60.0, seed=0)
    assert again is not None
    np.testing.assert_array_equal(again[0], path)  # deterministic for a seed


def test_rounds_respect_a_cap_on_inserted_waypoints(task: Task) -> None:
    edges = _edges(task)
    goals = _goals(task)
    deadline = clock() + 60.0
    assert rounds_search(task.q_initial, goals, edges, deadline, 0, most_inserted=0) is None
    found = rounds_search(task.q_initial, goals, edges, deadline, 0, most_inserted=2)
    assert found is None or found[0].shape[0] <= 4
    caps = {}
    for cap in range(1, 2 * SamplingOptions().rounds_depth + 1):
        hit = rounds_search(task.q_initial, goals, edges, deadline, 0, most_inserted=cap)
        caps[cap] = None if hit is None else hit[0].shape[0] - 2
        assert hit is None or caps[cap] <= cap
    assert caps[2 * SamplingOptions().rounds_depth] is not None  # the uncapped search plans it


def test_rounds_do_nothing_for_a_controller_that_moves_all_joints(task: Task) -> None:
    straight = replace(task, interpolation="joint_linear")
    edges = _edges(straight)
    assert rounds_search(task.q_initial, _goals(task), edges, clock() + 5, 0) is None


def test_the_planner_plans_the_task_through_the_rounds(task: Task, tmp_path: Path) -> None:
    result = plan(task, PlannerOptions(time_budget_s=20.0))  # first: compiles what it needs
    assert result.strategy == "sampling"
    assert result.extra["search"] == "joint_rounds"
    assert result.margin is not None and result.margin.visible
    assert result.verification is not None and result.verification.passed
    doc = load_plan_file(write_plan(tmp_path / "plan.json", result, task))
    assert check_plan(doc).passed
    without = PlannerOptions(time_budget_s=4.0, sampling=SamplingOptions(rounds_depth=0))
    with pytest.raises(NoVisiblePlanError) as info:
        plan(task, without)
    assert info.value.reason == "sampling_exhausted"  # the search ran, and found nothing


@pytest.mark.parametrize(
    ("field", "value"), [("rounds_width", 0), ("rounds_depth", -1), ("rounds_width", 2.5)]
)
def test_bad_rounds_settings_are_typed_errors(field: str, value: object) -> None:
    with pytest.raises(InvalidInputError) as info:
        SamplingOptions(**{field: value})  # type: ignore[arg-type]
    assert field in str(info.value)


@pytest.mark.parametrize("name", ["ur5_scenario", "panda_scenario"])
def test_the_example_arms_joint_by_joint_are_planned_through_the_rounds(name: str) -> None:
    """Not only the A465: UR5 and Panda (7 joints) with a joint-by-joint controller.

    Informed candidates off; without the rounds, RRT-Connect found nothing in 10 s for either
    (measured).
    """
    pytest.importorskip("example_robot_data")
    example = Path(__file__).resolve().parents[1] / "examples" / f"{name}.toml"
    task = replace(load_scenario(example).task, interpolation="joint_sequential")
    informed_off = SamplingOptions(gaussian_samples=0, view_steps=0)
    options = PlannerOptions(strategies=("direct", "sampling"), sampling=informed_off)
    result = plan(task, replace(options, time_budget_s=20.0))
    assert result.extra["search"] == "joint_rounds"  # measured: 1 and 2 inserted, 0.5 and 3 s
    assert result.margin is not None and result.margin.visible
    assert result.verification is not None and result.verification.passed
