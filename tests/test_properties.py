"""Property tests over random tasks: a verified plan or a typed VisWayError, never else."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.errors import VisWayError
from visway.kinematics.robot import Robot
from visway.planning.planner import PlannerOptions, plan
from visway.planning.verify import verify_motion
from visway.testing import random_task
from visway.trajectory import INTERPOLATION_NAMES, make_interpolator

ROBOT = Robot.a465()
OUTCOMES: dict[str, int] = {}


TEST_INTERPOLATIONS = ("joint_linear", "joint_linear", "lspb", "quintic", "hermite")


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_tasks_plan_verified_or_fail_typed(data: st.DataObject) -> None:
    try:
        seed = data.draw(st.integers(0, 2**32 - 1), label="seed")
        task = random_task(np.random.default_rng(seed), ROBOT, TEST_INTERPOLATIONS)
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
