"""Numeric IK and Cartesian tracking on arms without a closed form (moved here from tests)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.common import tag
from visway.kinematics.ik_a465 import a465_ik
from visway.kinematics.robot import Robot
from visway.trajectory import CartesianLinearInterpolator

pytest.importorskip("example_robot_data")

IK_CASE = "A465 numeric IK enumeration, one pose"
CART_CASE = "UR5 Cartesian segment (5 cm, 1000 fps sampling)"


@pytest.fixture(scope="module")
def a465_pose() -> tuple[Robot, np.ndarray]:
    robot = Robot.a465()
    pose = robot.flange_pose(np.radians([20, 30, 40, 50, 60, 70]))
    robot.numeric_solver(pose)  # compile / load the cache
    return robot, pose


def test_numeric_ik_visway(benchmark, a465_pose):
    robot, pose = a465_pose
    tag(benchmark, IK_CASE, "visway NumericIk (64 restarts)")
    benchmark(robot.numeric_solver, pose)


def test_numeric_ik_closed_form(benchmark, a465_pose):
    _, pose = a465_pose
    tag(benchmark, IK_CASE, "baseline: closed form a465_ik")
    benchmark(a465_ik, pose)


class _Enumerating:
    """Only the enumerating interface of a robot (the tracking before local IK)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        return self.robot.flange_pose(q)

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        return self.robot.ik_solutions(flange_in_base)


@pytest.fixture(scope="module")
def ur5_segment() -> tuple[Robot, np.ndarray]:
    robot = Robot.from_name("ur5")
    q0 = np.radians([0, -95, 80, -75, -90, 0])
    shift = np.eye(4)
    shift[:3, 3] = [0.05, 0.0, 0.0]
    q1 = robot.ik_nearest(robot.flange_pose(q0) @ shift, q0)
    return robot, np.stack([q0, q1])


def test_cartesian_local_ik(benchmark, ur5_segment):
    robot, waypoints = ur5_segment
    interpolator = CartesianLinearInterpolator(robot)
    interpolator.sample(waypoints, robot.limits, 1000.0)
    tag(benchmark, CART_CASE, "visway local IK tracking")
    benchmark(interpolator.sample, waypoints, robot.limits, 1000.0)


def test_cartesian_enumerating(benchmark, ur5_segment):
    robot, waypoints = ur5_segment
    interpolator = CartesianLinearInterpolator(_Enumerating(robot))
    tag(benchmark, CART_CASE, "baseline: nearest of all enumerated solutions")
    benchmark.pedantic(interpolator.sample, (waypoints, robot.limits, 1000.0), rounds=3)
