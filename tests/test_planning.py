"""Pose chain, candidate selection, virtual IBVS and the waypoint recursion on a hand task."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from visway.errors import NoVisiblePlanError, UnreachablePoseError
from visway.geometry import inverse
from visway.planning.ibvs import IbvsOptions, desired_normalised_points, run_ibvs
from visway.planning.planner import PlannerOptions, plan
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.planning.waypoints import WaypointOptions, half_distance_index
from visway.trajectory import INTERPOLATION_NAMES, make_interpolator


def test_pose_chain_reaches_the_desired_view(hand_task: Task) -> None:
    chain = hand_task.pose_chain()
    robot = hand_task.robot
    for q in robot.ik_solutions(chain.flange_in_base_desired):
        np.testing.assert_allclose(robot.flange_pose(q), chain.flange_in_base_desired, atol=1e-9)
        seen = inverse(robot.camera_pose(q)) @ chain.object_in_base
        np.testing.assert_allclose(seen, hand_task.object_in_camera_desired, atol=1e-9)
    seen0 = inverse(robot.camera_pose(hand_task.q_initial)) @ chain.object_in_base
    np.testing.assert_allclose(seen0, hand_task.object_in_camera_initial, atol=1e-12)


def test_candidates_are_reported_and_none_visible_without_waypoints(hand_task: Task) -> None:
    with pytest.raises(NoVisiblePlanError) as info:
        plan(hand_task, PlannerOptions(use_waypoints=False))
    candidates = info.value.partial
    assert len(candidates) == 8
    assert info.value.reason == "all_candidates_lose_target"
    for c in candidates:
        assert c.within_limits == hand_task.robot.limits.within(c.q)
        assert c.verdict in {"out_of_limits", "loses_target", "interpolation_failed"}
        if c.verdict == "loses_target":
            assert c.first_exit_time_s is not None and c.min_margin_px < 0


def test_ibvs_converges_with_straight_image_tracks(hand_task: Task) -> None:
    chain = hand_task.pose_chain()
    checker = hand_task.checker()
    xy = desired_normalised_points(
        hand_task.camera, hand_task.target, hand_task.object_in_camera_desired
    )
    result = run_ibvs(
        hand_task.robot,
        hand_task.camera,
        checker.points_in_base,
        xy,
        chain.camera_in_base_desired,
        hand_task.q_initial,
    )
    assert result.outcome == "converged"
    assert result.pixel_rms[-1] < 0.05
    assert np.all(np.diff(result.pixel_rms) <= 1e-9)  # exponential decrease
    pixels, _ = checker.project(result.path)
    start, end = pixels[0], pixels[-1]
    chord = end - start
    length = np.linalg.norm(chord, axis=1)
    normal = np.stack([-chord[:, 1], chord[:, 0]], axis=1) / length[:, None]
    deviation = np.abs(np.einsum("kpj,pj->kp", pixels - start, normal))
    # Measured on this task: tracks 50-332 px long deviate from their chords by at most
    # 20 px (11.8 % of that track, 6 % of the longest). The stacked least-squares law cannot
    # move 8 points exactly exponentially with 6 DoF, so the tracks are near-straight only.
    assert np.max(deviation / length[None, :]) < 0.15
    assert np.max(deviation) < 25.0


def test_ibvs_outcomes_are_detected(hand_task: Task) -> None:
    chain = hand_task.pose_chain()
    checker = hand_task.checker()
    xy = desired_normalised_points(
        hand_task.camera, hand_task.target, hand_task.object_in_camera_desired
    )
    args = (
        hand_task.robot,
        hand_task.camera,
        checker.points_in_base,
        xy,
        chain.camera_in_base_desired,
        hand_task.q_initial,
    )
    assert run_ibvs(*args, IbvsOptions(max_iterations=50)).outcome == "iteration_cap"
    robot = hand_task.robot
    from visway.kinematics.limits import JointLimits

    narrow = JointLimits(
        robot.limits.lower,
        hand_task.q_initial + 0.05,
        robot.limits.velocity,
        robot.limits.acceleration,
    )
    narrow_robot = type(robot)(
        robot.model, robot.flange_frame, robot.camera_in_flange, limits=narrow
    )
    stopped = run_ibvs(narrow_robot, *args[1:])
    assert stopped.outcome == "joint_limit"
    assert narrow_robot.limits.violations(stopped.path[-1])  # stopped where it left them
    stalled = run_ibvs(*args, IbvsOptions(stall_window=5, stall_ratio=1e-9))
    assert (stalled.outcome, stalled.iterations) == ("local_minimum", 5)
    assert run_ibvs(*args, IbvsOptions(diverge_ratio=1e-6)).outcome == "diverged"
    wide_border = replace(hand_task.camera, margin_px=380.0)
    assert run_ibvs(args[0], wide_border, *args[2:]).outcome == "target_lost"


def test_half_distance_index_is_eq_13() -> None:
    path = np.array([[0.0], [1.0], [2.0], [3.0], [2.0], [1.5], [3.0], [4.0]])
    # |f(1) - f(0)| = 4, half = 2; backwards from the end: 4, 3, 1.5 -> index 5
    assert half_distance_index(path, 0, 7) == 5


@pytest.mark.parametrize("interpolation", INTERPOLATION_NAMES)
def test_waypoint_plan_is_visible_for_every_interpolator(
    hand_task: Task, interpolation: str
) -> None:
    task = replace(hand_task, interpolation=interpolation)
    result = plan(task)
    assert result.visible and result.ibvs is not None
    assert result.ibvs.outcome == "converged"
    assert result.waypoint_count >= 3
    limits = task.robot.limits
    checker = task.checker()
    for q in result.waypoints:
        assert limits.within(q)
        assert checker.margin_at(q) >= 0
    goal = result.chosen
    np.testing.assert_array_equal(result.waypoints[-1], goal.q)  # snapped to exact IK
    np.testing.assert_allclose(
        task.robot.flange_pose(goal.q), task.pose_chain().flange_in_base_desired, atol=1e-9
    )
    verification = verify_motion(
        task.robot,
        task.camera,
        checker.points_in_base,
        make_interpolator(interpolation, task.robot),
        result.waypoints,
        10.0,
    )
    assert verification.passed
    assert result.verification is not None and result.verification.passed


def test_min_condition_rule_also_plans(hand_task: Task) -> None:
    options = PlannerOptions(waypoints=WaypointOptions(rule="min_condition"))
    result = plan(hand_task, options)
    assert result.visible


def test_unreachable_goal_is_typed(hand_task: Task) -> None:
    far = hand_task.object_in_camera_desired.copy()
    far[:3, 3] *= 4.0  # the camera would have to stand far away from the object
    task = replace(hand_task, object_in_camera_desired=far)
    with pytest.raises(UnreachablePoseError):
        plan(task)
