"""Planning that does not give up (issue 12): strategies in order, fewest waypoints, records."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from visway.cli.main import main
from visway.errors import InvalidInputError, NoVisiblePlanError, ScenarioError
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario, parse_scenario
from visway.planning.edges import EdgeChecker
from visway.planning.options import STRATEGY_NAMES, PlannerOptions
from visway.planning.planner import plan
from visway.planning.shortcut import fewest_waypoints
from visway.testing import make_task

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE / "scenarios"
FROZEN = sorted(SCENARIOS.glob("needs_*.toml"))


def _strategy_of(path: Path) -> str:
    name = path.stem.removeprefix("needs_")
    return next(s for s in STRATEGY_NAMES if name.startswith(s + "_"))


def test_there_is_a_frozen_task_per_later_strategy() -> None:
    assert {_strategy_of(p) for p in FROZEN} >= {"constrained_ibvs", "sampling"}


@pytest.mark.parametrize("path", FROZEN, ids=[p.stem for p in FROZEN])
def test_each_strategy_plans_where_the_earlier_ones_fail(path: Path, tmp_path: Path) -> None:
    task = load_scenario(path).task
    strategy = _strategy_of(path)
    earlier = STRATEGY_NAMES[: STRATEGY_NAMES.index(strategy)]
    with pytest.raises(NoVisiblePlanError) as info:
        plan(task, PlannerOptions(strategies=earlier))
    assert info.value.reason != "all_candidates_lose_target"  # the waypoint strategies ran
    result = plan(task)
    assert result.strategy == strategy
    assert [a.strategy for a in result.attempts] == [*earlier, strategy]
    assert all(a.outcome != "planned" for a in result.attempts[:-1])
    assert result.attempts[-1].outcome == "planned"
    assert result.margin is not None and result.margin.visible
    assert result.verification is not None and result.verification.passed
    doc = load_plan_file(write_plan(tmp_path / "plan.json", result, task))
    assert check_plan(doc).passed  # the same independent re-check as every plan
    assert main(["check", str(tmp_path / "plan.json")]) == 0


def test_the_search_is_deterministic_for_a_seed() -> None:
    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    a = plan(task, PlannerOptions(seed=3))
    b = plan(task, PlannerOptions(seed=3))
    assert a.strategy == b.strategy == "sampling"
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert a.seed == 3


def test_rrt_connect_plans_when_the_informed_candidates_are_turned_off() -> None:
    """OMPL's RRT-Connect, alone: no informed candidates, every goal solution at once."""
    from visway.planning.sampling import SamplingOptions

    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    opts = PlannerOptions(
        strategies=("direct", "sampling"),
        sampling=SamplingOptions(gaussian_samples=0, view_steps=0),
        time_budget_s=20.0,
        seed=1,
    )
    result = plan(task, opts)
    assert result.extra["search"] == "rrt_connect"
    assert result.margin is not None and result.margin.visible


def test_the_paper_experiments_plan_as_before() -> None:
    for name, strategy, count in (
        ("paper_experiment_1", "direct", 2),
        ("paper_experiment_2", "ibvs", 3),
    ):
        task = load_scenario(name).task
        default = plan(task)
        paper = plan(task, PlannerOptions(strategies=("direct", "ibvs"), shorten=False))
        assert default.strategy == strategy
        assert default.waypoint_count == count
        np.testing.assert_array_equal(default.waypoints, paper.waypoints)


def test_fewest_waypoints_never_lengthens_and_keeps_visibility() -> None:
    task = load_scenario(SCENARIOS / "between_samples.toml").task
    long = plan(task, PlannerOptions(strategies=("direct", "ibvs"), shorten=False))
    short = plan(task, PlannerOptions(strategies=("direct", "ibvs")))
    assert short.waypoint_count <= long.waypoint_count
    assert short.margin is not None and short.margin.visible
    edges = EdgeChecker(task.checker(), task.interpolator(), task.robot.limits, task.camera.fps)
    again = fewest_waypoints(long.waypoints, edges)
    assert again.shape[0] <= long.waypoint_count
    assert edges.proven_ok(again)
    np.testing.assert_array_equal(again[0], task.q_initial)
    np.testing.assert_array_equal(again[-1], long.waypoints[-1])


def test_a_plan_reports_every_attempt_in_the_file_and_on_the_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = SCENARIOS / "needs_constrained_ibvs_joint_linear.toml"
    assert main(["plan", str(path), "--out", str(tmp_path), "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "strategy: constrained_ibvs" in out and "ibvs (" in out and "seed 4" in out
    raw = json.loads((tmp_path / "plan.json").read_text())
    planning = raw["planning"]
    assert planning["strategy"] == "constrained_ibvs"
    assert [a["strategy"] for a in planning["attempts"]] == ["direct", "ibvs", "constrained_ibvs"]
    assert planning["seed"] == 4 and planning["time_s"] > 0


def test_a_failure_says_what_was_tried() -> None:
    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    with pytest.raises(NoVisiblePlanError) as info:
        plan(task, PlannerOptions(strategies=("direct", "ibvs", "constrained_ibvs")))
    assert "direct:" in str(info.value) and "ibvs:" in str(info.value)
    attempts = info.value.partial["attempts"]
    assert [a.strategy for a in attempts] == ["direct", "ibvs", "constrained_ibvs"]


@pytest.mark.parametrize("interpolation", ["lspb", "quintic", "hermite", "joint_sequential"])
def test_every_interpolator_goes_through_the_strategies(interpolation: str) -> None:
    task = make_task(interpolation=interpolation)
    try:
        result = plan(task, PlannerOptions(strategies=("direct", "sampling"), time_budget_s=5.0))
    except NoVisiblePlanError as exc:
        assert exc.reason == "sampling_exhausted"
        return
    assert result.strategy in ("direct", "sampling")
    assert result.margin is not None and result.margin.visible
    assert result.verification is not None and result.verification.passed


def test_a_ur5_plans_by_sampling_and_by_constrained_ibvs() -> None:
    pytest.importorskip("example_robot_data")
    task = load_scenario(HERE.parent / "examples" / "ur5_scenario.toml").task
    for strategy in ("sampling", "constrained_ibvs"):
        result = plan(task, PlannerOptions(strategies=("direct", strategy)))
        assert result.strategy == strategy
        assert result.margin is not None and result.margin.visible


def test_bad_planner_settings_are_typed_errors() -> None:
    for bad in (0.0, -1.0, float("nan"), 1e9):
        with pytest.raises(InvalidInputError, match="time_budget_s"):
            PlannerOptions(time_budget_s=bad)
    with pytest.raises(InvalidInputError, match="Did you mean 'sampling'"):
        PlannerOptions(strategies=("direct", "samplng"))
    with pytest.raises(InvalidInputError, match="at most once"):
        PlannerOptions(strategies=("direct", "direct"))
    for seed in (1.5, "3", -1, True):
        with pytest.raises(InvalidInputError, match="seed"):
            PlannerOptions(seed=seed)  # type: ignore[arg-type]


def test_bad_planner_keys_in_scenarios_and_options_at_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import tomllib

    doc = tomllib.loads((HERE.parent / "examples" / "side_view.toml").read_text())
    for key, value in (("time_budget_s", 0), ("strategies", ["dirct"]), ("seed", 1.5)):
        bad = {**doc, "planner": {**doc["planner"], key: value}}
        with pytest.raises(ScenarioError):
            parse_scenario(bad, base_dir=HERE.parent / "examples")
    sc = parse_scenario(
        {**doc, "planner": {**doc["planner"], "seed": 9, "strategies": ["direct", "sampling"]}},
        base_dir=HERE.parent / "examples",
    )
    assert sc.planner.seed == 9 and sc.planner.strategies == ("direct", "sampling")
    example = str(HERE.parent / "examples" / "side_view.toml")
    for argv in (["--time-budget", "-1"], ["--strategies", "direct,warp"], ["--seed", "-2"]):
        assert main(["plan", example, *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("visway: error:") and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_options_can_turn_shortening_off_per_plan() -> None:
    task = load_scenario(SCENARIOS / "between_samples.toml").task
    opts = replace(PlannerOptions(), strategies=("direct", "ibvs"), shorten=False)
    assert plan(task, opts).waypoint_count >= plan(task, replace(opts, shorten=True)).waypoint_count


def test_long_planning_prints_progress(capsys: pytest.CaptureFixture[str]) -> None:
    lines: list[str] = []
    task = load_scenario(SCENARIOS / "needs_sampling_joint_linear.toml").task
    plan(task, progress=lines.append)
    assert [line.split()[1] for line in lines] == ["ibvs", "constrained_ibvs", "sampling"]
    assert "budget left" in lines[-1]
    assert main(["plan", str(SCENARIOS / "needs_sampling_joint_linear.toml")]) == 0
    assert "trying sampling (constrained_ibvs:" in capsys.readouterr().out
