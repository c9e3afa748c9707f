"""Waypoints on a redundant arm: the goal snaps to the exact IK solution nearest the IBVS end."""

from __future__ import annotations

import numpy as np
import pytest

from visway.errors import VisWayError
from visway.geometry import inverse
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.testing import look_at
from visway.vision.camera import xc_hr70
from visway.vision.target import Target

pytest.importorskip("example_robot_data")


def test_panda_waypoint_plan_snaps_to_an_exact_goal() -> None:
    from visway.kinematics.robot import Robot

    robot = Robot.from_name("panda")
    rng = np.random.default_rng(3)
    lim = robot.limits
    for _ in range(60):
        q0 = lim.lower + (lim.upper - lim.lower) * rng.uniform(0.3, 0.7, robot.dof)
        q_goal = np.clip(q0 + rng.uniform(-1, 1, robot.dof), lim.lower, lim.upper)
        camera0 = robot.camera_pose(q0)
        obj = np.eye(4)
        obj[:3, 3] = camera0[:3, 3] + camera0[:3, 2] * rng.uniform(0.4, 0.7)
        desired = look_at(robot.camera_pose(q_goal)[:3, 3], obj[:3, 3], rng.uniform(-90, 90))
        try:
            task = Task(
                robot,
                xc_hr70(4.0),
                Target.cube(0.15),
                q0,
                inverse(camera0) @ obj,
                inverse(desired) @ obj,
            )
            result = plan(task)
        except VisWayError:
            continue
        if result.waypoint_count > 2 and result.chosen.verdict == "ibvs_goal":
            break
    else:
        pytest.fail("no Panda task needing an ibvs_goal waypoint plan in 60 draws")
    assert result.visible and result.verification is not None and result.verification.passed
    goal = result.waypoints[-1]
    np.testing.assert_allclose(
        robot.flange_pose(goal), task.pose_chain().flange_in_base_desired, atol=1e-6
    )
    assert lim.within(result.waypoints)
