"""One tiny run of each benchmark helper, so ``make test`` notices when they break."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks import baselines, common, kernels_v0, report
from visway import _kernels
from visway.planning.planner import PlannerOptions, plan


@pytest.fixture(scope="module")
def exp1() -> common.BenchTask:
    return common.experiment_1()


def test_naive_margins_match_kernel(exp1: common.BenchTask) -> None:
    task = exp1.task
    checker = task.checker()
    q = common.samples(task, 20, spread=0.3)
    fast = checker.margins(q)
    slow = baselines.naive_margins(task.robot, task.camera, checker.points_in_base, q)
    assert np.array_equal(np.isfinite(fast), np.isfinite(slow))
    np.testing.assert_allclose(fast[np.isfinite(fast)], slow[np.isfinite(slow)], atol=1e-9)
    old = kernels_v0.margins_along(*checker._chain, q, checker.points_in_base, *checker._intrinsics)
    new = _kernels.margins_along(checker._chain, q, checker.points_in_base, checker._intrinsics)
    np.testing.assert_array_equal(old, new)


def test_naive_plan_1_matches_planner(exp1: common.BenchTask) -> None:
    chosen = baselines.naive_plan_1(exp1.task)
    result = plan(exp1.task, PlannerOptions(verify_factor=None))
    assert chosen is not None
    np.testing.assert_allclose(chosen, result.waypoints[-1], atol=1e-12)


def test_naive_ibvs_runs() -> None:
    from visway.planning.ibvs import IbvsOptions

    task = common.experiment_2().task
    path, iterations = baselines.naive_ibvs(task, IbvsOptions(max_iterations=3))
    assert path.shape == (4, 6) and iterations == 3


def test_scaling_helpers() -> None:
    assert common.boxes_target(3).vertices_in(np.eye(4)).shape == (24, 3)
    assert "cpu" in common.machine()


def test_peer_ik_when_installed(exp1: common.BenchTask) -> None:
    if baselines.peer_available() is not None:
        pytest.skip(f"peer toolchain not installed: {baselines.peer_available()}")
    pytest.importorskip("roboticstoolbox")
    pose = exp1.task.pose_chain().flange_in_base_desired
    fk = baselines.peer_robot().fkine(exp1.task.robot.ik_solutions(pose)[0]).A
    np.testing.assert_allclose(fk, pose, atol=1e-9)


def test_report_renders(tmp_path: Path) -> None:
    def bench(case: str, variant: str, median: float, per: int = 1) -> dict[str, object]:
        stats = {"median": median, "min": median, "iqr": 0.0, "rounds": 3, "iterations": 1}
        info = {"case": case, "variant": variant, "per": per, "unit": "sample"}
        return {"stats": stats, "extra_info": info}

    data = {
        "benchmarks": [
            bench("visibility kernel, N=1000", "visway", 9e-5, 1000),
            bench("visibility kernel, N=1000", "baseline: loop", 2e-2, 1000),
            bench("experiment 2, whole plan", "visway plan(verify_factor=None)", 9e-3),
            bench("experiment 2, whole plan", "baseline: loop", 1e-1),
        ]
    }
    text = report.render(data, {"cpu": "x"})
    assert "90.0 ns/sample" in text and "| **missed** |" in text
