"""A465 closed-form IK: one pose, all 8 solutions."""

from __future__ import annotations

from benchmarks.baselines import peer_ik, peer_ik_solver
from benchmarks.common import tag
from visway.kinematics.ik_a465 import a465_ik

CASE = "A465 IK, one pose, all solutions"


def test_ik_visway(benchmark, exp1):
    pose = exp1.task.pose_chain().flange_in_base_desired
    a465_ik(pose)
    tag(benchmark, CASE, "visway a465_ik")
    benchmark(a465_ik, pose)


def test_ik_robot(benchmark, exp1):
    robot = exp1.task.robot
    pose = exp1.task.pose_chain().flange_in_base_desired
    tag(benchmark, CASE, "visway Robot.ik_solutions")
    benchmark(robot.ik_solutions, pose)


def test_ik_peer(benchmark, exp1, peer):
    pose = exp1.task.pose_chain().flange_in_base_desired
    peer_ik_solver()
    peer_ik(pose)
    tag(benchmark, CASE, "peer: RTB analytic_ik().solve")
    benchmark(peer_ik, pose)
