"""The Taylor bound of the path certificate on straight joint-space lines (issue 15).

Each piece of :class:`~visway.vision.taylor_bound.TaylorBound` against plain numbers: the
kernel's frames against Pinocchio's, the exact ``p'(0)`` and ``p''(0)`` against central
finite differences, the curvature and jerk bounds against second and third differences at
dense instants of the step (the largest measured / bound ratios are printed), the cubic's
first root against the cubic at dense points, and the step it takes against the margin at
dense instants. ``tests/test_path_margin.py`` checks that the kernel's walk (which
uses the same bound inline) takes the same points as the twin's.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway import _kernels
from visway.errors import InvalidInputError
from visway.kinematics.robot import Robot
from visway.testing import named_robot
from visway.vision.camera import xc_hr70
from visway.vision.margin_bound import ReferenceBounds, reference_coupling
from visway.vision.target import Box, Target
from visway.vision.taylor_bound import TaylorBound, cubic_reach
from visway.vision.visibility import VisibilityChecker

A465 = named_robot("a465")
RATIOS: list[float] = []
JERK_RATIOS: list[float] = []


def _robot(name: str) -> Robot:
    if name != "a465":
        pytest.importorskip("example_robot_data")
    return named_robot(name)


def _case(
    rng: np.random.Generator, robot: Robot
) -> tuple[VisibilityChecker, np.ndarray, np.ndarray]:
    """A box in front of the camera at ``q`` and a line ``Δ`` of up to 0.05-1.5 rad per joint."""
    lo, hi = robot.limits.lower, robot.limits.upper
    q = rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))
    line = rng.uniform(-1.0, 1.0, robot.dof) * rng.choice([0.05, 0.3, 1.5])
    cam = robot.camera_pose(q)
    obj = np.eye(4)
    obj[:3, 3] = cam[:3, 3] + cam[:3, 2] * rng.uniform(0.3, 0.9)
    camera = replace(
        xc_hr70(rng.uniform(3.5, 12.0)),
        margin_px=float(rng.uniform(0.0, 40.0)),
        near_m=float(rng.uniform(0.01, 0.2)),
    )
    target = Target((Box(rng.uniform(0.05, 0.25, 3)),))
    return VisibilityChecker(robot, camera, target, obj), q, line


def _in_camera(robot: Robot, points: np.ndarray, q: np.ndarray) -> np.ndarray:
    pose = robot.camera_pose(q)
    out: np.ndarray = (points - pose[:3, 3]) @ pose[:3, :3]
    return out


class _Setup(NamedTuple):
    robot: Robot
    rng: np.random.Generator
    checker: VisibilityChecker
    q: np.ndarray
    line: np.ndarray
    second: TaylorBound
    frames: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    geometry: np.ndarray


def _setup(seed: int, robot_name: str) -> _Setup:
    robot = _robot(robot_name)
    rng = np.random.default_rng(seed)
    checker, q, line = _case(rng, robot)
    pts = checker.points_in_base
    second = TaylorBound(robot, checker.camera, pts)
    geometry = ReferenceBounds(robot, checker.camera, pts).margin_geometry(q[None])[0]
    return _Setup(robot, rng, checker, q, line, second, second.frames(q), geometry)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_the_rate_is_exact_and_the_curvature_bound_holds(seed: int, robot_name: str) -> None:
    robot, rng, checker, q, line, second, frames, geometry = _setup(seed, robot_name)
    pts = checker.points_in_base
    # the kernel's frames (what advance_margin stores per point) are Pinocchio's
    kernel = _kernels.joint_frames(robot.chain.kernel_chain().astuple(), q[None])[0]
    n = robot.dof
    np.testing.assert_allclose(kernel[:9].reshape(3, 3), frames[0], atol=1e-12)
    np.testing.assert_allclose(kernel[9:12], frames[1], atol=1e-12)
    np.testing.assert_allclose(kernel[12 : 12 + 3 * n].reshape(n, 3), frames[2], atol=1e-12)
    np.testing.assert_allclose(kernel[12 + 3 * n :].reshape(n, 3), frames[3], atol=1e-12)
    p0, p1, p2 = second.derivatives(frames, line)
    np.testing.assert_allclose(p0, _in_camera(robot, pts, q), atol=1e-12)
    eps = 1e-6
    fd = (_in_camera(robot, pts, q + eps * line) - _in_camera(robot, pts, q - eps * line)) / (
        2 * eps
    )
    np.testing.assert_allclose(p1, fd, rtol=1e-6, atol=1e-7)
    eps = 1e-4
    fd2 = (
        _in_camera(robot, pts, q + eps * line) - 2.0 * p0 + _in_camera(robot, pts, q - eps * line)
    ) / eps**2
    np.testing.assert_allclose(p2, fd2, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(p2).max()))
    h = float(rng.choice([0.05, 0.3, 1.0]))
    bound = second.curvature(frames, geometry, line, h)
    eps = 1e-4
    worst = 0.0
    for t in np.linspace(0.0, h, 25):
        acc = (
            _in_camera(robot, pts, q + (t + eps) * line)
            - 2.0 * _in_camera(robot, pts, q + t * line)
            + _in_camera(robot, pts, q + (t - eps) * line)
        ) / eps**2
        worst = max(worst, float((np.linalg.norm(acc, axis=1) / bound).max()))
    RATIOS.append(worst)
    assert worst <= 1.0 + 1e-4
    jerk = second.jerk(frames, geometry, line, h, bound)
    eps = 2e-3
    worst = 0.0
    for t in np.linspace(2 * eps, h - 2 * eps, 25):  # the stencil inside the step
        third = (
            sum(
                w * _in_camera(robot, pts, q + (t + k * eps) * line)
                for w, k in ((-0.5, -2.0), (1.0, -1.0), (-1.0, 1.0), (0.5, 2.0))
            )
            / eps**3
        )
        worst = max(worst, float((np.linalg.norm(third, axis=1) / jerk).max()))
    JERK_RATIOS.append(worst)
    assert worst <= 1.0 + 1e-3


STEPS: list[float] = []


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_the_step_keeps_the_margin_at_dense_instants(seed: int, robot_name: str) -> None:
    _, rng, checker, q, line, second, frames, geometry = _setup(seed, robot_name)
    margin = float(geometry[0])
    if not margin > 0.0:
        return  # the walk starts from checked points at or above the floor
    floor = float(rng.uniform(-20.0, margin))
    rest = float(rng.choice([0.05, 0.3, 1.0]))
    h = second.step(frames, geometry, line, floor, rest)
    assert 0.0 <= h <= rest
    # the kernel's step from the same point (what advance_margin takes) is the twin's
    kernel = _kernels.taylor_step(
        checker.robot.chain.kernel_chain().astuple(),
        checker.points_in_base,
        checker.camera.kernel_intrinsics().astuple(),
        reference_coupling(checker.robot),
        np.stack([q, q + line]),
        0.0,
        floor,
        rest,
    )
    assert kernel == pytest.approx(h, rel=1e-9, abs=1e-15)
    STEPS.append(h / rest)
    dense = checker.margins(q + np.linspace(0.0, h, 400)[:, None] * line)
    assert dense.min() >= floor - 1e-9


@settings(max_examples=300, deadline=None)
@given(
    coef=st.tuples(
        st.floats(1e-6, 10.0),
        st.floats(-50.0, 50.0),
        st.floats(-50.0, 50.0),
        st.floats(1e-6, 200.0),
    ),
    cap=st.floats(1e-3, 2.0),
)
def test_the_cubic_reach_is_its_first_root(
    coef: tuple[float, float, float, float], cap: float
) -> None:
    alpha, beta, kappa, c = coef
    s = float(cubic_reach(np.array(alpha), np.array(beta), np.array(kappa), np.array(c), cap))
    assert 0.0 <= s <= cap

    def f(h: np.ndarray) -> np.ndarray:
        out: np.ndarray = alpha + h * (beta + h * (kappa - c * h))
        return out

    assert f(np.linspace(0.0, s, 2001)).min() >= -1e-9 * max(1.0, abs(alpha), abs(beta))
    if s < cap:  # a root: the cubic is below zero just after it
        assert f(np.array(min(cap, s * (1 + 1e-9) + 1e-12))) <= 1e-9 * max(1.0, abs(beta))
    # it never runs past a point where a dense scan finds the cubic below zero
    grid = np.linspace(0.0, cap, 20001)
    below = np.flatnonzero(f(grid) < 0.0)
    assert s <= (grid[below[0]] if below.size else cap) + 1e-12
    # and it reaches a simple first root (numpy's roots) to 1e-9 of it
    roots = np.roots([-c, kappa, beta, alpha])
    real = np.sort(roots[(np.abs(roots.imag) < 1e-12) & (roots.real > 0.0)].real)
    crossing = [r for r in real if r < cap and abs(beta + r * (2 * kappa - 3 * c * r)) > 1e-3]
    if crossing and f(np.linspace(0.0, crossing[0], 2001)[:-1]).min() > 0.0:
        assert s == pytest.approx(crossing[0], rel=1e-9)
    assert cubic_reach(np.array(0.0), np.array(beta), np.array(kappa), np.array(c), cap) == 0.0


def test_the_cubic_reach_over_many_random_cubics() -> None:
    """20,000 cubics over several decades at once: never past a root, and each first root."""
    rng = np.random.default_rng(15)
    N = 20_000
    alpha = 10 ** rng.uniform(-6, 1, N)
    beta = rng.uniform(-50, 50, N) * 10 ** rng.uniform(-3, 1, N)
    kappa = rng.uniform(-50, 50, N) * 10 ** rng.uniform(-3, 1, N)
    c = 10 ** rng.uniform(-6, 5, N)
    cap = 1.5
    s = cubic_reach(alpha, beta, kappa, c, cap)
    h = s[:, None] * np.linspace(0.0, 1.0, 200)[None]
    f = alpha[:, None] + h * (beta[:, None] + h * (kappa[:, None] - c[:, None] * h))
    assert f.min() >= -1e-9
    for i in range(0, N, 10):  # the first root, where it is simple, to 1e-9
        roots = np.roots([-c[i], kappa[i], beta[i], alpha[i]])
        real = np.sort(roots[(np.abs(roots.imag) < 1e-12) & (roots.real > 0.0)].real)
        first = real[0] if real.size else np.inf
        slope = beta[i] + first * (2 * kappa[i] - 3 * c[i] * first)
        if first < cap and abs(slope) > 1e-6:
            assert s[i] == pytest.approx(first, rel=1e-9)
        elif first >= cap:
            assert s[i] == cap


_SLIDER = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/><link name="l1"/><link name="tool"/>
  <joint name="j1" type="prismatic"><parent link="base"/><child link="l1"/>
    <axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="0.5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tool"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>
"""


def test_prismatic_chains_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "slider.urdf"
    path.write_text(_SLIDER)
    robot = Robot.from_urdf(path, "tool")
    assert TaylorBound.of(robot, xc_hr70(), np.zeros((1, 3))) is None
    with pytest.raises(InvalidInputError, match="revolute"):
        TaylorBound(robot, xc_hr70(), np.zeros((1, 3)))


def test_report_the_largest_ratio() -> None:
    if RATIOS:
        print(f"\nlargest measured |p''| / bound: {max(RATIOS):.3f} over {len(RATIOS)} steps")
    if JERK_RATIOS:
        print(f"largest measured |p'''| / bound: {max(JERK_RATIOS):.3f} ({len(JERK_RATIOS)})")
    if STEPS:
        print(f"steps: median {np.median(STEPS):.3f} of the rest ({len(STEPS)} steps)")
