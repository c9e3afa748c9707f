"""Tests of visway.trajectory: sampling rule, limits, path shapes, errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from visway.errors import (
    InterpolationError,
    InvalidInputError,
    ShapeError,
    UnreachablePoseError,
    VisWayError,
)
from visway.geometry import rotation_angle, slerp_rotation
from visway.kinematics.limits import JointLimits
from visway.trajectory import (
    INTERPOLATION_NAMES,
    CartesianKinematics,
    CartesianLinearInterpolator,
    HermiteInterpolator,
    Interpolator,
    JointSequentialInterpolator,
    LSPBInterpolator,
    NearestIkKinematics,
    QuinticInterpolator,
    Trajectory,
    make_interpolator,
)
from visway.trajectory.base import PiecewiseInterpolator

JOINT_NAMES = tuple(n for n in INTERPOLATION_NAMES if n != "cartesian_linear")
STRAIGHT = ("joint_linear", "lspb", "quintic")
WITH_ACCELERATION = ("lspb", "quintic", "hermite")


def make_limits(velocity: Any, acceleration: Any, dof: int = 6) -> JointLimits:
    return JointLimits(
        lower=np.full(dof, -10.0),
        upper=np.full(dof, 10.0),
        velocity=np.broadcast_to(np.asarray(velocity, dtype=float), (dof,)),
        acceleration=np.broadcast_to(np.asarray(acceleration, dtype=float), (dof,)),
    )


LIMITS = make_limits(np.linspace(0.8, 2.0, 6), np.linspace(1.5, 4.0, 6))
WAYPOINTS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, -0.5, 0.2, 0.0, 0.3, 0.1],
        [0.4, 0.3, -1.0, 0.5, 0.0, -0.2],
        [0.9, 0.3, -0.4, -0.5, 0.6, 0.2],
    ]
)


# --------------------------------------------------------------------------- checks


def check_sampling(tr: Trajectory, wp: np.ndarray, fps: float, name: str) -> None:
    assert tr.interpolation == name
    assert tr.t[0] == 0.0
    dt = np.diff(tr.t)
    assert np.all(dt >= 0.0)
    assert np.all(dt <= 1.0 / fps + 1e-12)
    assert tr.q.shape == (tr.t.shape[0], wp.shape[1])
    assert tr.waypoint_indices.shape == (wp.shape[0],)
    assert tr.waypoint_indices[0] == 0
    assert tr.waypoint_indices[-1] == tr.t.shape[0] - 1
    assert np.all(np.diff(tr.waypoint_indices) >= 0)
    np.testing.assert_array_equal(tr.q[tr.waypoint_indices], wp)
    np.testing.assert_array_equal(tr.q[0], wp[0])
    np.testing.assert_array_equal(tr.q[-1], wp[-1])
    assert tr.duration == tr.t[-1]
    for arr in (tr.t, tr.q, tr.waypoint_indices):
        assert not arr.flags.writeable


def check_velocity(tr: Trajectory, limits: JointLimits) -> None:
    dq = np.abs(np.diff(tr.q, axis=0))
    dt = np.diff(tr.t)[:, None]
    bound = limits.velocity * dt * (1.0 + 1e-9) + 1e-12
    assert np.all(dq <= bound), float(np.max(dq - bound))


def check_acceleration(tr: Trajectory, limits: JointLimits) -> None:
    dt = np.diff(tr.t)
    ok = dt >= 1e-6  # shorter steps only occur at segment ends; rounding dominates there
    v = np.diff(tr.q, axis=0)[ok] / dt[ok][:, None]
    dt_ok = dt[ok]
    # only pairs of consecutive kept steps
    kept = np.flatnonzero(ok)
    pair = np.diff(kept) == 1
    dv = np.abs(np.diff(v, axis=0))[pair]
    span = 0.5 * (dt_ok[:-1] + dt_ok[1:])[pair][:, None]
    bound = limits.acceleration * span * (1.0 + 1e-7) + 1e-8
    assert np.all(dv <= bound), float(np.max(dv - bound))


def segments(tr: Trajectory) -> list[tuple[int, np.ndarray]]:
    """(segment, sample rows from its start to its end waypoint included)."""
    idx = tr.waypoint_indices
    return [(j, tr.q[idx[j] : idx[j + 1] + 1]) for j in range(idx.shape[0] - 1)]


def check_straight(tr: Trajectory, wp: np.ndarray) -> None:
    for j, rows in segments(tr):
        q0, dq = wp[j], wp[j + 1] - wp[j]
        if np.array_equal(wp[j], wp[j + 1]):
            np.testing.assert_array_equal(rows, np.broadcast_to(q0, rows.shape))
            continue
        scale = float(np.max(np.abs(dq)))  # avoids underflow of dq @ dq for tiny segments
        unit = dq / scale
        s = (rows - q0) @ unit / (unit @ unit) / scale
        assert np.all(s >= -1e-12) and np.all(s <= 1.0 + 1e-12)
        assert np.all(np.diff(s) >= -1e-12)  # monotone progress along the segment
        np.testing.assert_allclose(rows, q0 + s[:, None] * dq, rtol=0, atol=1e-12)


def check_refinement(
    interp: Interpolator, wp: np.ndarray, limits: JointLimits, fps: float, atol: float = 1e-9
) -> None:
    coarse = interp.sample(wp, limits, fps)
    fine = interp.sample(wp, limits, 10.0 * fps)
    assert fine.duration == coarse.duration
    pos = np.clip(np.searchsorted(fine.t, coarse.t), 0, fine.t.shape[0] - 1)
    prev = np.clip(pos - 1, 0, None)
    nearest = np.where(np.abs(fine.t[prev] - coarse.t) < np.abs(fine.t[pos] - coarse.t), prev, pos)
    assert np.all(np.abs(fine.t[nearest] - coarse.t) <= 1e-9)
    np.testing.assert_allclose(fine.q[nearest], coarse.q, rtol=0, atol=atol)
    np.testing.assert_array_equal(fine.q[fine.waypoint_indices], wp)


def check_sequential(tr: Trajectory, wp: np.ndarray, order: np.ndarray) -> None:
    for j, rows in segments(tr):
        q0, q1 = wp[j], wp[j + 1]
        for row in rows:
            at_start = row[order] == q0[order]
            at_end = row[order] == q1[order]
            in_between = ~(at_start | at_end)
            assert np.count_nonzero(in_between) <= 1
            # the first joint (in order) not at its end is the moving one (or waiting);
            # every joint after it has not started yet
            not_done = np.flatnonzero(~at_end)
            p = int(not_done[0]) if not_done.size else order.shape[0]
            assert np.all(at_start[p + 1 :])


# --------------------------------------------------------------------------- per interpolator


@pytest.mark.parametrize("name", JOINT_NAMES)
@pytest.mark.parametrize("fps", [7.0, 30.0, 123.456])
def test_sampling_rule_and_limits(name: str, fps: float) -> None:
    interp = make_interpolator(name)
    assert isinstance(interp, Interpolator)
    assert interp.name == name
    tr = interp.sample(WAYPOINTS, LIMITS, fps)
    check_sampling(tr, WAYPOINTS, fps, name)
    check_velocity(tr, LIMITS)
    if name in WITH_ACCELERATION:
        check_acceleration(tr, LIMITS)
    if name in STRAIGHT:
        check_straight(tr, WAYPOINTS)
    if name == "joint_sequential":
        check_sequential(tr, WAYPOINTS, np.arange(6))
    check_refinement(interp, WAYPOINTS, LIMITS, fps)


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_repeated_waypoints_share_one_sample(name: str) -> None:
    wp = np.array([WAYPOINTS[0], WAYPOINTS[1], WAYPOINTS[1], WAYPOINTS[2], WAYPOINTS[2]])
    tr = make_interpolator(name).sample(wp, LIMITS, 25.0)
    check_sampling(tr, wp, 25.0, name)
    check_velocity(tr, LIMITS)
    idx = tr.waypoint_indices
    assert idx[1] == idx[2] and idx[3] == idx[4] == tr.t.shape[0] - 1
    assert np.all(np.diff(tr.t) > 0.0)  # no duplicated sample


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_all_waypoints_equal(name: str) -> None:
    wp = np.array([WAYPOINTS[1]] * 3)
    tr = make_interpolator(name).sample(wp, LIMITS, 30.0)
    assert tr.t.tolist() == [0.0] and tr.duration == 0.0
    assert tr.waypoint_indices.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(tr.q[0], wp[0])


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_position_matches_samples(name: str) -> None:
    interp = make_interpolator(name)
    tr = interp.sample(WAYPOINTS, LIMITS, 40.0)
    rng = np.random.default_rng(0)
    perm = rng.permutation(tr.t.shape[0])
    q = interp.position(WAYPOINTS, LIMITS, tr.t[perm])
    np.testing.assert_allclose(q, tr.q[perm], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(interp.position(WAYPOINTS, LIMITS, tr.waypoint_times), WAYPOINTS)
    with pytest.raises(InvalidInputError):
        interp.position(WAYPOINTS, LIMITS, [tr.duration + 1.0])
    with pytest.raises(ShapeError):
        interp.position(WAYPOINTS, LIMITS, [[0.0]])


def test_joint_linear_constant_velocity_and_duration() -> None:
    lim = make_limits([1.0, 2.0], [1.0, 1.0], dof=2)
    wp = np.array([[0.0, 0.0], [0.5, 3.0]])
    tr = make_interpolator("joint_linear").sample(wp, lim, 10.0)
    assert tr.duration == pytest.approx(1.5)
    v = np.diff(tr.q, axis=0) / np.diff(tr.t)[:, None]
    np.testing.assert_allclose(v, np.broadcast_to([1.0 / 3.0, 2.0], v.shape), rtol=1e-12)


def test_lspb_durations() -> None:
    lim = make_limits(1.0, 1.0, dof=1)
    interp = LSPBInterpolator()
    assert interp.duration([[0.0], [1.0]], lim) == pytest.approx(2.0)  # triangle
    assert interp.duration([[0.0], [4.0]], lim) == pytest.approx(5.0)  # dq/v + v/a
    # synchronisation: the slow joint sets the profile, the other follows
    lim2 = make_limits([1.0, 10.0], [1.0, 10.0], dof=2)
    assert interp.duration([[0.0, 0.0], [4.0, 1.0]], lim2) == pytest.approx(5.0)
    tr = interp.sample([[0.0], [4.0]], lim, 1000.0)
    v = np.diff(tr.q[:, 0]) / np.diff(tr.t)
    assert v.max() == pytest.approx(1.0, abs=1e-6)  # cruise at the limit


def test_quintic_durations_and_shape() -> None:
    interp = QuinticInterpolator()
    assert interp.duration([[0.0], [1.0]], make_limits(1.0, 100.0, dof=1)) == pytest.approx(1.875)
    assert interp.duration([[0.0], [1.0]], make_limits(100.0, 1.0, dof=1)) == pytest.approx(
        math.sqrt(10.0 / math.sqrt(3.0))
    )
    lim = make_limits(10.0, 1.0, dof=1)
    tr = interp.sample([[0.0], [2.0]], lim, 2000.0)
    acc = np.diff(tr.q[:, 0], 2) / np.diff(tr.t)[0] ** 2
    assert np.max(np.abs(acc)) == pytest.approx(1.0, rel=1e-3)  # acceleration-limited


def test_hermite_two_waypoints_is_zero_velocity_cubic() -> None:
    lim = make_limits(1.0, 100.0, dof=1)
    interp = HermiteInterpolator()
    tr = interp.sample([[0.0], [1.0]], lim, 200.0)
    assert tr.duration == pytest.approx(1.5)  # peak speed 1.5 dq / T limited to vmax
    u = tr.t / tr.duration
    np.testing.assert_allclose(tr.q[:, 0], 3 * u**2 - 2 * u**3, atol=1e-12)


def test_hermite_does_not_stop_at_interior_waypoints() -> None:
    wp = np.array([[0.0], [1.0], [2.0]])
    tr = HermiteInterpolator().sample(wp, make_limits(1.0, 100.0, dof=1), 100.0)
    k = tr.waypoint_indices[1]
    v = (tr.q[k + 1, 0] - tr.q[k - 1, 0]) / (tr.t[k + 1] - tr.t[k - 1])
    assert v > 0.5
    check_velocity(tr, make_limits(1.0, 100.0, dof=1))


def test_sequential_custom_order() -> None:
    order = (5, 4, 3, 2, 1, 0)
    interp = JointSequentialInterpolator(order=order)
    tr = interp.sample(WAYPOINTS, LIMITS, 30.0)
    check_sampling(tr, WAYPOINTS, 30.0, "joint_sequential")
    check_sequential(tr, WAYPOINTS, np.array(order))
    first_move = tr.q[1] != WAYPOINTS[0]
    assert first_move.tolist() == [False] * 5 + [True]
    expected = np.sum(np.abs(np.diff(WAYPOINTS, axis=0)) / LIMITS.velocity)
    assert tr.duration == pytest.approx(expected)


@pytest.mark.parametrize("order", [(0, 0, 1), (1, 2, 3), (0.0, 1.0), (True, False)])
def test_sequential_bad_order(order: Any) -> None:
    with pytest.raises(InvalidInputError):
        JointSequentialInterpolator(order=order)


def test_sequential_order_size_mismatch() -> None:
    with pytest.raises(InvalidInputError):
        JointSequentialInterpolator(order=(1, 0)).sample(WAYPOINTS, LIMITS, 30.0)


# --------------------------------------------------------------------------- property tests

finite = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False, allow_subnormal=False)


@st.composite
def problems(draw: st.DrawFn) -> tuple[np.ndarray, JointLimits, float]:
    m = draw(st.integers(2, 4))
    rows = [draw(st.lists(finite, min_size=6, max_size=6)) for _ in range(m)]
    wp = np.array(rows)
    # hermite is uniformly stretched: a tiny segment between long ones would make the
    # whole motion very long; keep every segment of reasonable length
    assume(bool(np.all(np.max(np.abs(np.diff(wp, axis=0)), axis=1) >= 0.2)))
    vel = draw(st.lists(st.floats(0.3, 3.0), min_size=6, max_size=6))
    acc = draw(st.lists(st.floats(0.5, 10.0), min_size=6, max_size=6))
    fps = draw(st.floats(5.0, 60.0))
    return wp, make_limits(vel, acc), fps


@pytest.mark.parametrize("name", JOINT_NAMES)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(problem=problems())
def test_random_problems(name: str, problem: tuple[np.ndarray, JointLimits, float]) -> None:
    wp, limits, fps = problem
    interp = make_interpolator(name)
    tr = interp.sample(wp, limits, fps)
    check_sampling(tr, wp, fps, name)
    check_velocity(tr, limits)
    if name in WITH_ACCELERATION:
        check_acceleration(tr, limits)
    if name in STRAIGHT:
        check_straight(tr, wp)
    if name == "joint_sequential":
        check_sequential(tr, wp, np.arange(6))
    check_refinement(interp, wp, limits, fps)


# --------------------------------------------------------------------------- cartesian


class FakeKinematics:
    """6 joints: flange position = q[:3], rotation = exp3(q[3:]); one IK solution."""

    def __init__(self) -> None:
        self.ik_calls = 0

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        out = np.eye(4)
        out[:3, :3] = pin.exp3(np.asarray(q[3:], dtype=float))
        out[:3, 3] = q[:3]
        return out

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        self.ik_calls += 1
        return np.concatenate([flange_in_base[:3, 3], pin.log3(flange_in_base[:3, :3])])[None]


class WallKinematics(FakeKinematics):
    """Unreachable beyond x = 0.5."""

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        if flange_in_base[0, 3] > 0.5:
            raise UnreachablePoseError("beyond the wall", received=flange_in_base[0, 3])
        return super().ik_solutions(flange_in_base)


class FlipKinematics(FakeKinematics):
    """The only IK solution changes branch (joint 6 + 1 rad) beyond x = 0.5."""

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        sol = super().ik_solutions(flange_in_base)
        if flange_in_base[0, 3] > 0.5:
            sol[0, 5] += 1.0
        return sol


class RedundantKinematics(FakeKinematics):
    """Joint 6 does not move the flange; IK offers joint 6 = 0 or 1."""

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        return super().flange_pose(np.concatenate([q[:5], [0.0]]))

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        sol = super().ik_solutions(flange_in_base)[0]
        return np.array([np.concatenate([sol[:5], [0.0]]), np.concatenate([sol[:5], [1.0]])])


CART_WAYPOINTS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.3, -0.2, 0.1, 0.4, -0.3, 0.2],
        [0.3, 0.2, 0.4, -0.2, 0.5, 0.6],
    ]
)


def test_cartesian_moves_on_a_straight_line_with_slerp() -> None:
    kin = FakeKinematics()
    assert isinstance(kin, CartesianKinematics)
    interp = make_interpolator("cartesian_linear", kinematics=kin)
    assert isinstance(interp, CartesianLinearInterpolator)
    fps = 50.0
    kin.ik_calls = 0
    tr = interp.sample(CART_WAYPOINTS, LIMITS, fps)
    check_sampling(tr, CART_WAYPOINTS, fps, "cartesian_linear")
    check_velocity(tr, LIMITS)
    idx = tr.waypoint_indices
    # IK is solved on the fine planning grid and at every interior sample
    n_fine = interp.fine_steps * (CART_WAYPOINTS.shape[0] - 1)
    assert kin.ik_calls == n_fine + tr.t.shape[0] - CART_WAYPOINTS.shape[0]
    for j in range(CART_WAYPOINTS.shape[0] - 1):
        start = kin.flange_pose(CART_WAYPOINTS[j])
        end = kin.flange_pose(CART_WAYPOINTS[j + 1])
        dp = end[:3, 3] - start[:3, 3]
        t0, t1 = tr.t[idx[j]], tr.t[idx[j + 1]]
        for k in range(idx[j], idx[j + 1] + 1):
            pose = kin.flange_pose(tr.q[k])
            f = float((pose[:3, 3] - start[:3, 3]) @ dp / (dp @ dp))
            # straight line, constant Cartesian speed
            np.testing.assert_allclose(pose[:3, 3], start[:3, 3] + f * dp, atol=1e-12)
            assert f == pytest.approx((tr.t[k] - t0) / (t1 - t0), abs=1e-9)
            expected_rot = slerp_rotation(start[:3, :3], end[:3, :3], f)
            np.testing.assert_allclose(pose[:3, :3], expected_rot, atol=1e-12)
            assert rotation_angle(expected_rot.T @ pose[:3, :3]) < 1e-7
    check_refinement(interp, CART_WAYPOINTS, LIMITS, 20.0)


def test_cartesian_velocity_limit_is_reached() -> None:
    kin = FakeKinematics()
    interp = CartesianLinearInterpolator(kin)
    tr = interp.sample(CART_WAYPOINTS[:2], LIMITS, 200.0)
    v = np.abs(np.diff(tr.q, axis=0)) / np.diff(tr.t)[:, None]
    assert np.max(v / LIMITS.velocity) > 0.95


def test_cartesian_unreachable_line() -> None:
    wp = np.array([[0.0] * 6, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(WallKinematics()).sample(wp, LIMITS, 30.0)
    info = err.value.received
    assert info["segment"] == 0 and info["reason"] == "unreachable"
    assert 0.5 < info["fraction"] <= 0.51
    assert "segment 0" in str(err.value) and "workspace" in str(err.value)
    assert isinstance(err.value.__cause__, UnreachablePoseError)


def test_cartesian_branch_change() -> None:
    wp = np.array([[0.0] * 6, [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(FlipKinematics()).sample(wp, LIMITS, 30.0)
    assert err.value.received["reason"] == "branch_change"
    assert 0.5 < err.value.received["fraction"] <= 0.51


def test_cartesian_waypoint_on_other_branch() -> None:
    wp = np.array([[0.0] * 6, [0.2, 0.1, 0.0, 0.1, 0.0, 1.0]])
    with pytest.raises(InterpolationError, match="another IK branch") as err:
        CartesianLinearInterpolator(RedundantKinematics()).sample(wp, LIMITS, 30.0)
    assert err.value.received["reason"] == "other_branch"
    assert err.value.received["segment"] == 0


def test_cartesian_leaves_position_limits() -> None:
    lim = JointLimits(
        lower=np.full(6, -0.1), upper=np.full(6, 0.1), velocity=np.ones(6), acceleration=np.ones(6)
    )
    wp = np.array([[0.0] * 6, [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]])
    CartesianLinearInterpolator(FakeKinematics()).sample(wp, lim, 30.0)  # fine
    wp_far = np.array([[0.0] * 6, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(FakeKinematics()).sample(wp_far, lim, 30.0)
    assert err.value.received["reason"] == "joint_limits"


def test_cartesian_needs_kinematics() -> None:
    with pytest.raises(InvalidInputError, match="kinematics"):
        make_interpolator("cartesian_linear")
    with pytest.raises(InvalidInputError):
        CartesianLinearInterpolator(object())  # type: ignore[arg-type]


class LocalKinematics(FakeKinematics):
    """FakeKinematics without a closed form: IK near a hint (``ik_solutions`` must not run)."""

    has_closed_form_ik = False

    def __init__(self) -> None:
        super().__init__()
        self.nearest_calls = 0

    def ik_solutions(self, flange_in_base: np.ndarray) -> np.ndarray:
        raise AssertionError("local tracking must not enumerate IK solutions")

    def ik_nearest(self, flange_in_base: np.ndarray, q_hint: np.ndarray) -> np.ndarray:
        self.nearest_calls += 1
        return super().ik_solutions(flange_in_base)[0]


class LocalWallKinematics(LocalKinematics):
    def ik_nearest(self, flange_in_base: np.ndarray, q_hint: np.ndarray) -> np.ndarray:
        if flange_in_base[0, 3] > 0.5:
            raise UnreachablePoseError("beyond the wall", received=flange_in_base[0, 3])
        return super().ik_nearest(flange_in_base, q_hint)


class LocalFlipKinematics(LocalKinematics):
    def ik_nearest(self, flange_in_base: np.ndarray, q_hint: np.ndarray) -> np.ndarray:
        sol = super().ik_nearest(flange_in_base, q_hint)
        if flange_in_base[0, 3] > 0.5:
            sol[5] += 1.0
        return sol


class LocalRedundantKinematics(LocalKinematics):
    """Joint 6 does not move the flange; local IK keeps the hint's joint 6."""

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        return super().flange_pose(np.concatenate([q[:5], [0.0]]))

    def ik_nearest(self, flange_in_base: np.ndarray, q_hint: np.ndarray) -> np.ndarray:
        sol = super().ik_nearest(flange_in_base, q_hint)
        return np.concatenate([sol[:5], [q_hint[5]]])


class Redundant7Kinematics(LocalRedundantKinematics):
    """7 joints, joint 7 does not move the flange (a redundant arm's self-motion)."""

    def flange_pose(self, q: np.ndarray) -> np.ndarray:
        return FakeKinematics.flange_pose(self, q[:6])

    def ik_nearest(self, flange_in_base: np.ndarray, q_hint: np.ndarray) -> np.ndarray:
        sol = LocalKinematics.ik_nearest(self, flange_in_base, q_hint[:6])
        return np.concatenate([sol, [q_hint[6]]])


def test_cartesian_local_ik_tracks_the_line() -> None:
    kin = LocalKinematics()
    assert isinstance(kin, NearestIkKinematics)
    interp = CartesianLinearInterpolator(kin)
    assert interp.local_ik
    fps = 50.0
    tr = interp.sample(CART_WAYPOINTS, LIMITS, fps)
    check_sampling(tr, CART_WAYPOINTS, fps, "cartesian_linear")
    check_velocity(tr, LIMITS)
    reference = CartesianLinearInterpolator(FakeKinematics()).sample(CART_WAYPOINTS, LIMITS, fps)
    np.testing.assert_allclose(tr.t, reference.t, atol=1e-12)
    np.testing.assert_allclose(tr.q, reference.q, atol=1e-12)
    # one local solve per fine step and per interior sample
    n_fine = interp.fine_steps * (CART_WAYPOINTS.shape[0] - 1)
    assert kin.nearest_calls == n_fine + tr.t.shape[0] - CART_WAYPOINTS.shape[0]
    check_refinement(interp, CART_WAYPOINTS, LIMITS, 20.0)


def test_cartesian_closed_form_kinematics_enumerate() -> None:
    kin = LocalKinematics()
    kin.has_closed_form_ik = True  # type: ignore[misc]
    assert not CartesianLinearInterpolator(kin).local_ik
    assert not CartesianLinearInterpolator(FakeKinematics()).local_ik


def test_cartesian_local_ik_errors() -> None:
    wp = np.array([[0.0] * 6, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(LocalWallKinematics()).sample(wp, LIMITS, 30.0)
    info = err.value.received
    assert info["segment"] == 0 and info["reason"] == "unreachable"
    assert 0.5 < info["fraction"] <= 0.51
    assert isinstance(err.value.__cause__, UnreachablePoseError)
    wp = np.array([[0.0] * 6, [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(LocalFlipKinematics()).sample(wp, LIMITS, 30.0)
    assert err.value.received["reason"] == "branch_change"
    assert 0.5 < err.value.received["fraction"] <= 0.51
    wp = np.array([[0.0] * 6, [0.2, 0.1, 0.0, 0.1, 0.0, 1.0]])
    with pytest.raises(InterpolationError, match="another IK branch") as err:
        CartesianLinearInterpolator(LocalRedundantKinematics()).sample(wp, LIMITS, 30.0)
    assert err.value.received["reason"] == "other_branch"
    lim = JointLimits(
        lower=np.full(6, -0.1), upper=np.full(6, 0.1), velocity=np.ones(6), acceleration=np.ones(6)
    )
    wp_far = np.array([[0.0] * 6, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InterpolationError) as err:
        CartesianLinearInterpolator(LocalKinematics()).sample(wp_far, lim, 30.0)
    assert err.value.received["reason"] == "joint_limits"


def test_cartesian_local_ik_steers_the_self_motion_of_redundant_arms() -> None:
    limits = make_limits(np.ones(7), np.ones(7), dof=7)
    wp = np.array([[0.0] * 7, [0.2, 0.1, 0.0, 0.1, 0.0, 0.3, 0.04]])
    tr = CartesianLinearInterpolator(Redundant7Kinematics()).sample(wp, limits, 30.0)
    np.testing.assert_array_equal(tr.q[-1], wp[-1])
    assert np.all(np.abs(np.diff(tr.q[:, 6])) < 0.01)  # the free joint moves smoothly
    # the free joint too far to pull toward within a step: the waypoint is another branch
    coarse = CartesianLinearInterpolator(Redundant7Kinematics(), fine_steps=2)
    with pytest.raises(InterpolationError) as err:
        coarse.sample(wp, limits, 30.0)
    assert err.value.received["reason"] == "other_branch"


# --------------------------------------------------------------------------- bad input


def test_names_registry() -> None:
    assert list(INTERPOLATION_NAMES) == sorted(INTERPOLATION_NAMES)
    assert set(INTERPOLATION_NAMES) == {
        "cartesian_linear",
        "hermite",
        "joint_linear",
        "joint_sequential",
        "lspb",
        "quintic",
    }
    with pytest.raises(InvalidInputError, match="Did you mean 'lspb'") as err:
        make_interpolator("lpsb")
    assert err.value.expected == INTERPOLATION_NAMES
    with pytest.raises(InvalidInputError, match="valid names"):
        make_interpolator("zzz")


@pytest.mark.parametrize("name", JOINT_NAMES)
@pytest.mark.parametrize(
    ("waypoints", "error"),
    [
        (np.zeros((1, 6)), ShapeError),
        (np.zeros((3, 5)), ShapeError),
        (np.zeros(6), ShapeError),
        (np.zeros((2, 3, 6)), ShapeError),
        (np.array([[0.0] * 6, [np.nan] + [0.0] * 5]), InvalidInputError),
        (np.array([[0.0] * 6, [np.inf] + [0.0] * 5]), InvalidInputError),
        ([["a"] * 6, [0.0] * 6], InvalidInputError),
    ],
)
def test_bad_waypoints(name: str, waypoints: Any, error: type[VisWayError]) -> None:
    with pytest.raises(error) as err:
        make_interpolator(name).sample(waypoints, LIMITS, 30.0)
    assert err.value.expected is not None


@pytest.mark.parametrize("fps", [0.0, -1.0, math.nan, math.inf, True, "30"])
def test_bad_fps(fps: Any) -> None:
    with pytest.raises(InvalidInputError) as err:
        make_interpolator("lspb").sample(WAYPOINTS, LIMITS, fps)
    assert err.value.received is not None


def test_bad_limits_type() -> None:
    with pytest.raises(InvalidInputError):
        make_interpolator("quintic").sample(WAYPOINTS, "limits", 30.0)  # type: ignore[arg-type]


def traj(t: Any, q: Any, idx: Any) -> Trajectory:
    return Trajectory(
        t=np.array(t), q=np.array(q), waypoint_indices=np.array(idx), interpolation="x"
    )


def test_trajectory_validation() -> None:
    good = traj([0.0, 0.5], [[0.0], [1.0]], [0, 1])
    assert good.duration == 0.5 and good.dof == 1
    np.testing.assert_array_equal(good.waypoint_times, [0.0, 0.5])
    with pytest.raises(ShapeError):
        traj([0.0, 0.5], [[0.0]], [0, 1])
    with pytest.raises(InvalidInputError):
        traj([0.1, 0.5], [[0.0], [1.0]], [0, 1])
    with pytest.raises(InvalidInputError):
        traj([0.0, -0.5], [[0.0], [1.0]], [0, 1])
    with pytest.raises(InvalidInputError):
        traj([0.0, 0.5], [[0.0], [1.0]], [0, 0])
    with pytest.raises(InvalidInputError):
        traj([0.0, 0.5], [[0.0], [1.0]], [0.0, 1.0])
    with pytest.raises(InvalidInputError):
        traj([0.0, 0.5], [[0.0], [np.nan]], [0, 1])
    with pytest.raises(ValueError):
        good.q[0, 0] = 2.0


@settings(max_examples=150, deadline=None)
@given(
    name=st.sampled_from(JOINT_NAMES),
    rows=st.integers(2, 5),
    where=st.integers(0, 29),
    bad=st.sampled_from([math.nan, math.inf, -math.inf]),
    twice=st.booleans(),
    values=st.lists(finite, min_size=30, max_size=30),
)
def test_checked_plan_rejects_non_finite_waypoints(
    name: str, rows: int, where: int, bad: float, twice: bool, values: list[float]
) -> None:
    """A non-finite joint anywhere (even the same one in two rows) is named, on every path.

    ``joint_linear``'s fast path does not sum the waypoints (its durations flag them): it
    must still end in the same error as the full checks.
    """
    wp = np.array(values[: rows * 6]).reshape(rows, 6)
    r, c = divmod(where % (rows * 6), 6)
    wp[r, c] = bad
    if twice:
        wp[(r + 1) % rows, c] = bad
    interp = make_interpolator(name)
    assert isinstance(interp, PiecewiseInterpolator)
    with pytest.raises(InvalidInputError, match="finite"):
        interp.checked_plan(wp, LIMITS)
    wp[np.isnan(wp) | np.isinf(wp)] = 0.5
    got, _plan, durations = interp.checked_plan(wp, LIMITS)
    assert got is wp and np.all(np.isfinite(durations))
