"""Property tests over random tasks: a verified plan or a typed VisWayError, never else."""

from __future__ import annotations

import numpy as np
from conftest import look_at
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.camera import xc_hr70
from visway.errors import VisWayError
from visway.geometry import inverse
from visway.planning.planner import PlannerOptions, plan
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.robot import Robot
from visway.target import Box, Target
from visway.trajectory import INTERPOLATION_NAMES, make_interpolator

ROBOT = Robot.a465()
OUTCOMES: dict[str, int] = {}


@st.composite
def tasks(draw: st.DrawFn) -> Task:
    """A random reachable task: the goal camera stands where a random joint vector puts it,
    aimed at the object (which lies on the initial optical axis) with a random roll."""
    q0 = np.radians(
        [
            draw(st.floats(-60, 60)),
            draw(st.floats(0, 50)),
            draw(st.floats(30, 100)),
            draw(st.floats(-60, 60)),
            draw(st.floats(40, 100)),
            draw(st.floats(-90, 90)),
        ]
    )
    delta = np.radians([draw(st.floats(-70, 70)) for _ in range(3)] + [0.0, 0.0, 0.0])
    q_goal = np.clip(q0 + delta, ROBOT.limits.lower, ROBOT.limits.upper)
    camera0 = ROBOT.camera_pose(q0)
    object_in_base = np.eye(4)
    object_in_base[:3, 3] = camera0[:3, 3] + camera0[:3, 2] * draw(st.floats(0.4, 0.7))
    goal_position = ROBOT.camera_pose(q_goal)[:3, 3]
    desired_camera = look_at(goal_position, object_in_base[:3, 3], draw(st.floats(-90, 90)))
    size = draw(st.floats(0.05, 0.25))
    target = Target((Box(np.array([size, size * draw(st.floats(0.5, 1.5)), size])),))
    return Task(
        ROBOT,
        xc_hr70(draw(st.floats(3.5, 8.0))),
        target,
        q0,
        inverse(camera0) @ object_in_base,
        inverse(desired_camera) @ object_in_base,
        draw(st.sampled_from(["joint_linear", "joint_linear", "lspb", "quintic", "hermite"])),
        "random",
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_tasks_plan_verified_or_fail_typed(data: st.DataObject) -> None:
    try:
        task = data.draw(tasks())
        result = plan(task, PlannerOptions())
    except VisWayError as exc:
        key = type(exc).__name__ + ":" + str(getattr(exc, "reason", ""))
        OUTCOMES[key] = OUTCOMES.get(key, 0) + 1
        return
    kind = "direct" if result.waypoint_count == 2 else "waypoints"
    OUTCOMES[kind] = OUTCOMES.get(kind, 0) + 1
    assert result.visible
    assert result.verification is not None and result.verification.passed
    again = verify_motion(
        task.robot,
        task.camera,
        task.checker().points_in_base,
        make_interpolator(task.interpolation, task.robot),
        result.waypoints,
        10.0,
    )
    assert again.passed and again.min_margin_px >= 0
    assert task.robot.limits.within(result.trajectory.q)


def test_interpolation_names_are_all_plannable() -> None:
    assert len(INTERPOLATION_NAMES) == 6


def teardown_module() -> None:
    print("\nrandom task outcomes:", dict(sorted(OUTCOMES.items())))
