"""Shared fixtures; the builders live in :mod:`visway.testing`."""

from __future__ import annotations

import pytest

from visway.kinematics.robot import Robot
from visway.planning.task import Task
from visway.testing import make_task


@pytest.fixture(scope="session")
def a465() -> Robot:
    return Robot.a465()


@pytest.fixture(scope="session")
def hand_task(a465: Robot) -> Task:
    return make_task(robot=a465)
