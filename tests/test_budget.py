"""The planning budget's clock stops while Numba compiles: a cold cache spends no budget."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from numba import njit
from numba.core import event

from visway.errors import NoVisiblePlanError
from visway.io.scenario import load_scenario
from visway.planning import strategies
from visway.planning.budget import clock, compile_seconds
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan

SCENARIOS = Path(__file__).resolve().parent / "scenarios"


def _compiling(seconds: float) -> None:
    """What a kernel's cache miss looks like to the planner: nested compile events."""
    outer = event.trigger_event("numba:compile", data={})  # type: ignore[no-untyped-call]
    inner = event.trigger_event("numba:compile", data={})  # type: ignore[no-untyped-call]
    with outer, inner:
        time.sleep(seconds)  # counted once


def test_the_clock_stops_while_numba_compiles() -> None:
    wall, budget, before = time.perf_counter(), clock(), compile_seconds()
    _compiling(0.3)
    spent = clock() - budget
    assert spent <= time.perf_counter() - wall - 0.3
    assert compile_seconds() - before >= 0.3
    time.sleep(0.05)  # outside a compilation the clock runs
    assert clock() - budget >= spent + 0.05


def test_a_real_compilation_is_counted() -> None:
    @njit  # a fresh function, not cached: its first call compiles
    def twice_plus_one(x: float) -> float:
        return x * 2.0 + 1.0

    before, wall, budget = compile_seconds(), time.perf_counter(), clock()
    assert twice_plus_one(1.5) == 4.0
    compiled = compile_seconds() - before
    assert compiled > 0.0
    assert clock() - budget <= time.perf_counter() - wall - compiled
    again = compile_seconds()
    assert twice_plus_one(2.5) == 6.0  # compiled already: nothing more is counted
    assert compile_seconds() == again


def _delay_the_search(monkeypatch: pytest.MonkeyPatch, seconds: float, compiling: bool) -> None:
    """Spend ``seconds`` [s] before the sampling search, compiling or not."""
    search = strategies.sampling_search

    def delayed(*args: Any, **kwargs: Any) -> Any:
        if compiling:
            _compiling(seconds)
        else:
            time.sleep(seconds)
        return search(*args, **kwargs)

    monkeypatch.setattr(strategies, "sampling_search", delayed)


@pytest.mark.parametrize("compiling", [True, False], ids=["compiling", "busy"])
def test_a_cold_cache_does_not_spend_the_search_budget(
    monkeypatch: pytest.MonkeyPatch, compiling: bool
) -> None:
    """1.5 s before the search: compiling leaves the 1 s budget whole, other work spends it."""
    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    _delay_the_search(monkeypatch, 1.5, compiling)
    options = PlannerOptions(strategies=("direct", "sampling"), time_budget_s=1.0)
    if compiling:
        result = plan(task, options)
        assert result.strategy == "sampling"
        assert result.margin is not None and result.margin.visible
        assert result.planning_time_s >= 1.5  # the reported time stays wall time
    else:
        with pytest.raises(NoVisiblePlanError) as info:
            plan(task, options)
        assert info.value.reason == "sampling_exhausted"
        assert "before the deadline" in str(info.value)


def test_the_plan_file_and_the_terminal_say_how_long_compiling_took(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from visway.cli.report import plan_summary
    from visway.io.plan_file import load_plan_file, write_plan

    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    _delay_the_search(monkeypatch, 0.2, compiling=True)
    result = plan(task, PlannerOptions(strategies=("direct", "sampling")))
    assert result.extra["compile_s"] >= 0.2
    assert "s compiling kernels" in plan_summary(result)
    doc = load_plan_file(write_plan(tmp_path / "plan.json", result, task))
    assert doc.raw["planning"]["compile_s"] >= 0.2
    monkeypatch.undo()
    warm = plan(task, PlannerOptions(strategies=("direct", "sampling")))
    assert warm.extra["compile_s"] == 0.0  # the kernels are compiled by now
    assert "compiling" not in plan_summary(warm)


@pytest.mark.parametrize("compiling", [True, False], ids=["compiling", "busy"])
def test_rrt_connect_stops_on_the_budget_clock(
    monkeypatch: pytest.MonkeyPatch, compiling: bool
) -> None:
    """OMPL's search: 1.5 s in its first edge check spends a 1 s budget only when not compiling."""
    from visway.planning import sampling
    from visway.planning.edges import EdgeChecker

    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    goals = task.robot.ik_solutions(task.pose_chain().flange_in_base_desired)
    goals = goals[[task.robot.limits.within(g) for g in goals]]
    edges = EdgeChecker(task.checker(), task.interpolator(), task.robot.limits, task.camera.fps)
    quick = EdgeChecker.quick
    calls = []

    def first_check_slow(self: EdgeChecker, a: Any, b: Any) -> bool:
        if not calls and compiling:
            _compiling(1.5)
        elif not calls:
            time.sleep(1.5)
        calls.append(1)
        return bool(quick(self, a, b))

    monkeypatch.setattr(EdgeChecker, "quick", first_check_slow)
    found = sampling._rrt_connect(task.q_initial, goals, edges, clock() + 1.0, 1, 0.5)
    assert calls  # the search ran its edge checks
    if compiling:
        assert found is not None
        path, goal = found
        assert path[0] == pytest.approx(task.q_initial)
        assert path[-1] == pytest.approx(goals[goal])
    else:
        assert found is None
