"""The A465 kernels of cartesian_linear agree with the Python tracking (their reference)."""

from __future__ import annotations

import math
import pickle
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from visway import _kernels
from visway.errors import InterpolationError, VisWayError
from visway.kinematics.ik_a465 import A465_KERNEL_PARAMS, a465_ik
from visway.kinematics.robot import Robot
from visway.planning.edges import EdgeChecker
from visway.testing import random_task
from visway.trajectory import CartesianLinearInterpolator
from visway.trajectory.cartesian_kernel import track_line
from visway.trajectory.cartesian_plan import FlangeLine

ROBOT = Robot.a465()
LIMITS = ROBOT.limits
FAST = CartesianLinearInterpolator(ROBOT)
REFERENCE = CartesianLinearInterpolator(ROBOT, use_kernel=False)


def _outcome(interp: CartesianLinearInterpolator, wp: np.ndarray, fps: float) -> Any:
    try:
        return interp.sample(wp, LIMITS, fps)
    except InterpolationError as exc:
        return exc.received


def _same_error(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for key, value in a.items():
        if isinstance(value, float):
            assert math.isclose(value, b[key], rel_tol=0.0, abs_tol=1e-9), key
        else:
            assert value == b[key], key


@st.composite
def edges(draw: st.DrawFn) -> tuple[np.ndarray, float]:
    """2-3 A465 waypoints inside the limits, random steps (many fail to track), a frame rate."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    count = draw(st.integers(2, 3))
    sigma = draw(st.floats(0.005, 0.8))
    rows = [rng.uniform(LIMITS.lower, LIMITS.upper)]
    for _ in range(count - 1):
        rows.append(np.clip(rows[-1] + rng.normal(0.0, sigma, 6), LIMITS.lower, LIMITS.upper))
    return np.array(rows), draw(st.floats(5.0, 60.0))


def test_kernel_is_used_for_the_a465_closed_form_only() -> None:
    assert FAST.kernel_ik
    assert not REFERENCE.kernel_ik
    numeric = Robot.a465(ik_solver=None)
    assert not CartesianLinearInterpolator(numeric).kernel_ik  # local numeric IK: Python


@settings(max_examples=60, deadline=None)
@given(
    v=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    scale=st.sampled_from([1e-9, 1e-6, 1e-3, 1.0]),
)
def test_so3_exp_matches_pinocchio(v: list[float], scale: float) -> None:
    vec = np.array(v) * scale
    out = np.empty((3, 3))
    _kernels._so3_exp(vec[0], vec[1], vec[2], out)
    np.testing.assert_allclose(out, pin.exp3(vec), rtol=0.0, atol=1e-15)


@settings(max_examples=80, deadline=None)
@given(edge=edges())
def test_sampled_motion_matches_the_reference(edge: tuple[np.ndarray, float]) -> None:
    """Same joints (1e-9 rad) and times, or the same error (segment, reason, fraction)."""
    wp, fps = edge
    fast, ref = _outcome(FAST, wp, fps), _outcome(REFERENCE, wp, fps)
    if isinstance(ref, dict) or isinstance(fast, dict):
        assert isinstance(ref, dict) and isinstance(fast, dict)
        _same_error(fast, ref)
        event(f"error: {ref['reason']}")
        return
    event("sampled")
    assert fast.q.shape == ref.q.shape
    np.testing.assert_allclose(fast.t, ref.t, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(fast.q, ref.q, rtol=0.0, atol=1e-9)
    times = np.linspace(0.0, float(ref.t[-1]), 17)
    np.testing.assert_allclose(
        FAST.position(wp, LIMITS, times), REFERENCE.position(wp, LIMITS, times), atol=1e-9
    )


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(seed=st.integers(0, 2**32 - 1), sigma=st.floats(0.01, 0.6))
@example(seed=133711775, sigma=0.453125)  # the kernel's margin 4e-13 px below the floor
def test_edge_check_matches_the_reference(seed: int, sigma: float) -> None:
    """The one-kernel edge check: the smallest margin of the reference's samples, same verdict."""
    rng = np.random.default_rng(seed)
    try:
        task = random_task(rng, ROBOT, ["cartesian_linear"])
    except VisWayError:
        return
    checker = task.checker()
    fps = task.camera.fps
    fast = EdgeChecker(checker, CartesianLinearInterpolator(ROBOT), LIMITS, fps)
    ref = EdgeChecker(checker, REFERENCE, LIMITS, fps)
    qa = task.q_initial
    for qb in (qa + rng.normal(0.0, sigma, 6), task.q_initial + 0.3 * sigma):
        inputs = fast.interpolator.edge_inputs(qa, qb, LIMITS, fast.step_rad)  # type: ignore[attr-defined]
        margin = checker.tracked_edge_margin(qa, qb, fps, inputs, -math.inf)
        samples = ref.path_samples(qa, qb)
        event("no motion" if samples is None else "motion")
        if samples is None:
            assert margin == -math.inf
        else:
            inside = np.all((samples >= LIMITS.lower) & (samples <= LIMITS.upper), axis=1)
            want = float(np.min(np.where(inside, checker.margins(samples), -math.inf)))
            assert margin is not None
            assert margin == pytest.approx(want, abs=1e-6) or margin == want
            for floor in (fast.floor_px, want):  # stopping at the first group below the floor
                stopped = checker.tracked_edge_margin(qa, qb, fps, inputs, floor)
                assert stopped is not None
                if abs(want - floor) <= 1e-6:  # at the floor itself the verdict is rounding's
                    assert stopped >= floor - 1e-6
                else:
                    assert (stopped >= floor) == (want >= floor)
                assert stopped >= want or stopped == pytest.approx(want, abs=1e-6)
        verdict = fast.quick(qa, qb)
        event(f"visible edge: {verdict}")
        assert verdict == ref.quick(qa, qb)


def test_an_unclean_pose_is_left_to_the_reference() -> None:
    """A line the kernel does not take (rotation 1e-10 off orthonormal): Python tracks it."""
    qa = np.array([0.1, 0.5, 1.0, 0.3, 0.8, 0.2])
    pa, pb = ROBOT.flange_pose(qa), ROBOT.flange_pose(qa + 0.05)
    r0 = pa[:3, :3] * (1.0 + 1e-10)
    line = FlangeLine(pa[:3, 3], pb[:3, 3] - pa[:3, 3], r0, pb[:3, :3])
    fractions = np.linspace(0.0, 1.0, 11)[1:]
    out = np.empty((10, 6))
    assert track_line(line, fractions, qa, LIMITS, FAST._settings(), out) == 0
    np.testing.assert_allclose(
        FAST._track_run(line, fractions, qa, LIMITS, 0),
        REFERENCE._track_run(line, fractions, qa, LIMITS, 0),
        atol=1e-12,
    )


def test_plans_are_kept_per_waypoints_and_limits() -> None:
    interp = CartesianLinearInterpolator(ROBOT)
    wp = np.array([[0.1, 0.5, 1.0, 0.3, 0.8, 0.2], [0.2, 0.55, 1.05, 0.35, 0.85, 0.25]])
    first = interp.plan(wp, LIMITS)
    assert interp.plan(wp.copy(), LIMITS) is first
    other = Robot.a465().limits
    assert interp.plan(wp, other) is not first  # another limits object: planned again
    for k in range(16):
        interp.plan(wp + 1e-3 * (k + 1), LIMITS)
    assert interp.plan(wp, LIMITS) is not first  # evicted
    wp[0, 0] = 0.3  # the caller's array changing later does not change a kept plan
    assert first.waypoints[0, 0] == 0.1


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    spread=st.sampled_from([0.0, 0.05, 0.5, 3.0]),
    wrap=st.booleans(),
    tie=st.booleans(),
)
def test_nearest_ik_is_the_closest_of_all_solutions(
    seed: int, spread: float, wrap: bool, tie: bool
) -> None:
    """Branch and bound picks what the argmin over every a465_ik solution picks."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, 6)
    pose = ROBOT.flange_pose(q)
    sols = a465_ik(pose)
    prev = q + rng.normal(0.0, spread, 6) + (2.0 * math.pi * rng.integers(-1, 2, 6))
    if tie:  # half way between two solutions: the first of equals must win
        prev = 0.5 * (sols[0] + sols[-1])
    cand = sols + 2.0 * math.pi * np.round((prev - sols) / (2.0 * math.pi)) if wrap else sols
    dist = np.max(np.abs(cand - prev), axis=1)
    out = np.empty(6)
    got = _kernels.a465_ik_nearest(pose, A465_KERNEL_PARAMS, prev, wrap, out)
    best = int(np.argmin(dist))
    assert got == dist[best]
    np.testing.assert_array_equal(out, cand[best])


def test_nearest_ik_out_of_reach() -> None:
    pose = np.eye(4)
    pose[:3, 3] = [5.0, 0.0, 0.0]
    assert (
        _kernels.a465_ik_nearest(pose, A465_KERNEL_PARAMS, np.zeros(6), True, np.empty(6)) == -1.0
    )


def test_copies_leave_the_kept_plans_behind() -> None:
    interp = CartesianLinearInterpolator(ROBOT)
    wp = np.array([[0.1, 0.5, 1.0, 0.3, 0.8, 0.2], [0.2, 0.55, 1.05, 0.35, 0.85, 0.25]])
    first = interp.sample(wp, LIMITS, 30.0)
    clone = pickle.loads(pickle.dumps(interp))
    assert clone._plans == {} and clone.kernel_ik
    np.testing.assert_array_equal(clone.sample(wp, LIMITS, 30.0).q, first.q)
