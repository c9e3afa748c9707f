"""The paper's second experiment (Section V.E): IBVS near a singularity, DLS, 1-2 waypoints."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from visway.errors import NoVisiblePlanError
from visway.io.scenario import load_scenario
from visway.kinematics.dh import A465_DH, dh_forward
from visway.planning.ibvs import IbvsOptions, desired_normalised_points, run_ibvs
from visway.planning.planner import PlannerOptions, plan
from visway.planning.results import Plan
from visway.planning.task import Task
from visway.trajectory import INTERPOLATION_NAMES


@pytest.fixture(scope="module")
def task() -> Task:
    return load_scenario("paper_experiment_2").task


@pytest.fixture(scope="module")
def result(task: Task) -> Plan:
    return plan(task)


def _ibvs(task: Task, use_dls: bool):  # type: ignore[no-untyped-def]
    chain = task.pose_chain()
    xy = desired_normalised_points(task.camera, task.target, task.object_in_camera_desired)
    return run_ibvs(
        task.robot,
        task.camera,
        task.checker().points_in_base,
        xy,
        chain.camera_in_base_desired,
        task.q_initial,
        IbvsOptions(use_dls=use_dls),
    )


def test_dls_converges_through_the_shoulder_singularity(task: Task) -> None:
    run = _ibvs(task, use_dls=True)
    assert run.outcome == "converged"
    assert run.path.shape[0] > 1000  # "over a thousand" IBVS points
    k = int(np.argmin(run.sigma_min))
    assert run.sigma_min[k] < 1e-3  # measured 5.5e-5
    flange = dh_forward(A465_DH, run.path[k])
    wrist = flange[:3, 3] - A465_DH[5].d * flange[:3, 2]
    assert np.hypot(wrist[0], wrist[1]) < 1e-3  # wrist centre on the joint-1 axis


def test_plain_pseudo_inverse_misbehaves_there(task: Task) -> None:
    dls, pinv = _ibvs(task, use_dls=True), _ibvs(task, use_dls=False)
    assert pinv.outcome != "converged"
    assert pinv.outcome == "joint_limit"  # q1 swings, q5 leaves its +105 deg limit
    assert pinv.max_joint_step_rad > 3 * dls.max_joint_step_rad


def test_one_or_two_waypoints_restore_visibility(task: Task, result: Plan) -> None:
    assert result.visible and result.ibvs is not None
    assert 1 <= result.waypoint_count - 2 <= 2
    assert result.ibvs.path_points > 1000
    assert result.verification is not None and result.verification.passed
    checker = task.checker()
    for q in result.waypoints[1:-1]:
        assert task.robot.limits.within(q)
        assert checker.margin_at(q) >= 0


@pytest.mark.parametrize("interpolation", INTERPOLATION_NAMES)
def test_every_interpolator_plans_or_fails_typed(task: Task, interpolation: str) -> None:
    """Joint-space interpolations that move all joints together plan experiment 2.

    Near the shoulder singularity a Cartesian line between IBVS points makes q1 jump
    (the controller could not run it) and joint-by-joint moves of even neighbouring IBVS
    points swing the image by more than the margin: those two end in a typed failure.
    """
    paper_only = PlannerOptions(strategies=("direct", "ibvs"))
    try:
        plan_i = plan(replace(task, interpolation=interpolation), paper_only)
    except NoVisiblePlanError as exc:
        assert interpolation in {"cartesian_linear", "joint_sequential"}
        assert exc.reason == "recursion_limit"
        # the later strategies plan it, or fail typed
        try:
            plan_i = plan(replace(task, interpolation=interpolation))
        except NoVisiblePlanError:
            return
        assert plan_i.strategy in {"constrained_ibvs", "sampling"}
    assert plan_i.visible
    assert plan_i.verification is not None and plan_i.verification.passed


def test_plan_runs_only_what_was_asked_and_the_demo_compares_damping(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``visway plan`` plans; the DLS-versus-pseudo-inverse comparison is the demo's."""
    from visway.cli.main import main

    assert main(["plan", "paper_experiment_2"]) == 0
    plan_out = capsys.readouterr().out
    assert "waypoints" in plan_out
    assert "pseudo-inverse" not in plan_out
    assert main(["demo", "--out", str(tmp_path)]) == 0
    demo_out = capsys.readouterr().out
    assert "plain pseudo-inverse" in demo_out
    assert "damped least squares" in demo_out
