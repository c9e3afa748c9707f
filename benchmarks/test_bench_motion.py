"""Issue 18: the default continuous-motion check against the 10x sampled re-check."""

from __future__ import annotations

import pytest

from benchmarks.common import ROOT, tag
from visway.io.scenario import load_scenario
from visway.planning.motion_check import motion_margin
from visway.planning.planner import plan
from visway.planning.verify import verify_motion

BETWEEN = ROOT / "tests" / "scenarios" / "between_samples.toml"


def _motion(name: str):  # type: ignore[no-untyped-def]
    task = load_scenario(BETWEEN if name == "joint_sequential waypoints" else name).task
    return task, plan(task).waypoints


CASES = ["paper_experiment_1", "paper_experiment_2", "joint_sequential waypoints"]


@pytest.mark.parametrize("name", CASES)
def test_margin_over_the_whole_motion(benchmark, name):
    task, wp = _motion(name)
    checker, interp = task.checker(), task.interpolator()
    args = (checker, interp, wp, task.robot.limits, task.camera.fps)
    result = motion_margin(*args)
    tag(
        benchmark,
        f"motion check, {name}",
        "default: margin at every instant (kernel bound)",
        instants=result.instants,
        waypoints=int(wp.shape[0]),
    )
    benchmark(motion_margin, *args)


@pytest.mark.parametrize("name", CASES)
def test_sampled_recheck_10x(benchmark, name):
    task, wp = _motion(name)
    args = (task.robot, task.camera, task.checker().points_in_base, task.interpolator(), wp, 10.0)
    verify_motion(*args)
    tag(benchmark, f"motion check, {name}", "before: re-check at 10x (reference)")
    benchmark(verify_motion, *args)
