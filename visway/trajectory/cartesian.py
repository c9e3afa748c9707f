"""Cartesian straight-line motion of the flange, joint values by inverse kinematics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from visway.errors import InterpolationError, InvalidInputError, ShapeError, UnreachablePoseError
from visway.geometry import as_transform, slerp_rotation
from visway.limits import JointLimits
from visway.trajectory.base import FloatArray, PiecewiseInterpolator

__all__ = ["CartesianKinematics", "CartesianLinearInterpolator", "CartesianSegmentPlan"]

_TWO_PI = 2.0 * math.pi


@runtime_checkable
class CartesianKinematics(Protocol):
    """Forward and (all-solution) inverse kinematics of the flange."""

    def flange_pose(self, q: FloatArray) -> FloatArray:
        """Flange pose in the base frame, (4, 4), for joint values ``q`` (n,) [rad]."""
        ...

    def ik_solutions(self, flange_in_base: FloatArray) -> FloatArray:
        """All joint solutions (K, n) [rad] reaching the (4, 4) flange pose.

        May return K = 0 rows or raise :class:`~visway.errors.UnreachablePoseError`
        when the pose is out of reach.
        """
        ...


def _joint_distance(a: FloatArray, b: FloatArray, wrap: bool) -> FloatArray:
    """Per-joint difference ``a - b``, wrapped to [-pi, pi) when ``wrap``."""
    diff = a - b
    if wrap:
        diff = np.mod(diff + math.pi, _TWO_PI) - math.pi
    out: FloatArray = diff
    return out


@dataclass
class _Line:
    """The flange line of one segment: start pose and displacement."""

    p0: FloatArray
    dp: FloatArray
    r0: FloatArray
    r1: FloatArray

    def pose(self, fraction: float) -> FloatArray:
        out = np.eye(4)
        out[:3, :3] = slerp_rotation(self.r0, self.r1, fraction)
        out[:3, 3] = self.p0 + fraction * self.dp
        return out


@dataclass(frozen=True)
class CartesianSegmentPlan:
    """Flange lines between consecutive waypoints, with the IK tracking needed to sample them.

    Attributes:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations [s], shape (M - 1,).
        fine_fractions: Per segment, the fine-grid fractions along the line, (S + 1,).
        fine_q: Per segment, the tracked IK solution at each fine fraction, (S + 1, n)
            (first row the start waypoint).
        interpolator: The interpolator whose IK tracking and options are used.
        limits: The joint limits (position limits are checked while tracking).
        lines: Per segment, the flange line, or ``None`` for identical waypoints.
    """

    waypoints: FloatArray
    durations: FloatArray
    fine_fractions: tuple[FloatArray, ...] = field(repr=False)
    fine_q: tuple[FloatArray, ...] = field(repr=False)
    interpolator: CartesianLinearInterpolator = field(repr=False)
    limits: JointLimits = field(repr=False)
    lines: tuple[_Line | None, ...] = field(repr=False)

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad] (K, n) at ``local_times`` (K,) [s] into ``segment``.

        IK is solved at every requested time; the solution kept is the one closest to
        the latest preceding point, either the previous requested time or the fine-grid
        point before it (the fine grid was tracked while planning).

        Raises:
            InterpolationError: IK fails or jumps at a requested time.
        """
        line = self.lines[segment]
        fractions = self.fine_fractions[segment]
        fine_q = self.fine_q[segment]
        out = np.empty((local_times.shape[0], self.waypoints.shape[1]))
        if line is None:  # zero-duration segment (identical waypoints)
            out[:] = self.waypoints[segment]
            return out
        dur = float(self.durations[segment])
        prev_f = 0.0
        prev_q = self.waypoints[segment]
        for k, t in enumerate(local_times.tolist()):
            f = min(max(t / dur, 0.0), 1.0) if dur > 0.0 else 1.0
            fine_k = int(np.searchsorted(fractions, f, side="right") - 1)
            if fractions[fine_k] > prev_f:
                prev_f, prev_q = float(fractions[fine_k]), fine_q[fine_k]
            q = self.interpolator._track(line, f, prev_q, self.limits, segment)
            out[k] = q
            prev_f, prev_q = f, q
        return out


class CartesianLinearInterpolator(PiecewiseInterpolator):
    """Flange position on the straight line, orientation by slerp, joints by IK.

    For each segment the flange poses of the two waypoints are computed; the line
    ``p(f) = p0 + f (p1 - p0)``, ``R(f) = slerp(R0, R1, f)``, ``f`` in [0, 1], is tracked on
    a fine grid of ``fine_steps`` steps, keeping at each step the IK solution closest
    (max abs joint difference) to the previous one. The segment is run at constant
    Cartesian speed (``f = t / D``) with ``D`` the smallest duration keeping every joint
    within its velocity limit, estimated on the fine grid as the largest slope
    ``|dq_i / df|`` plus the largest change of slope between neighbouring steps (a margin
    for the slope peak between grid points). Acceleration limits are not applied (the
    speed jumps at the waypoints, as for :class:`JointLinearInterpolator`).

    At sampling time IK is solved at every returned sample (never interpolated). The
    segment ends are the waypoints themselves.

    Args:
        kinematics: Forward/inverse kinematics, see :class:`CartesianKinematics`.
        fine_steps: Number of steps of the planning grid per segment (>= 2).
        jump_threshold: Largest accepted joint change [rad] between consecutive tracked
            points; a larger one means an IK branch change or a singularity crossing.
        branch_tolerance: Largest accepted difference [rad] between the tracked solution
            at the end of a line and the next waypoint.
        wrap_angles: Treat joint values as angles: IK solutions are matched modulo 2 pi
            and unwrapped to continue the previous point (all joints revolute).
        check_position_limits: Raise if the tracked joints leave ``limits.lower/upper``.

    Raises:
        InvalidInputError: Bad options or a ``kinematics`` without the two methods.

    Sampling raises :class:`~visway.errors.InterpolationError` whose ``received`` is a
    dict with ``segment`` (0-based), ``fraction`` (along the line, in [0, 1]) and
    ``reason``: ``"unreachable"`` (IK fails: the line leaves the workspace),
    ``"branch_change"`` (nearest solution jumps by more than ``jump_threshold``),
    ``"joint_limits"``, ``"other_branch"`` (the next waypoint is on another IK branch
    than the end of the line) or ``"full_turn"`` (it differs by a multiple of 2 pi).
    """

    name = "cartesian_linear"

    def __init__(
        self,
        kinematics: CartesianKinematics,
        *,
        fine_steps: int = 200,
        jump_threshold: float = 0.5,
        branch_tolerance: float = 1e-6,
        wrap_angles: bool = True,
        check_position_limits: bool = True,
    ) -> None:
        if not isinstance(kinematics, CartesianKinematics):
            raise InvalidInputError(
                "kinematics must provide flange_pose(q) and ik_solutions(flange_in_base)",
                received=type(kinematics).__name__,
                expected="CartesianKinematics",
            )
        if isinstance(fine_steps, bool) or not isinstance(fine_steps, int) or fine_steps < 2:
            raise InvalidInputError(
                f"fine_steps must be an int >= 2, got {fine_steps!r}",
                received=fine_steps,
                expected="int >= 2",
            )
        for label, value in (
            ("jump_threshold", jump_threshold),
            ("branch_tolerance", branch_tolerance),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInputError(
                    f"{label} must be finite and > 0, got {value!r}",
                    received=value,
                    expected="finite > 0",
                )
        self.kinematics = kinematics
        self.fine_steps = fine_steps
        self.jump_threshold = float(jump_threshold)
        self.branch_tolerance = float(branch_tolerance)
        self.wrap_angles = bool(wrap_angles)
        self.check_position_limits = bool(check_position_limits)

    @staticmethod
    def _error(
        segment: int, fraction: float, reason: str, detail: str, **extra: Any
    ) -> InterpolationError:
        return InterpolationError(
            f"cartesian_linear: segment {segment} (waypoint {segment} -> {segment + 1}) "
            f"fails at fraction {fraction:.4f} of the line: {detail}",
            received={"segment": segment, "fraction": fraction, "reason": reason, **extra},
            expected="a continuous IK solution along the whole line",
        )

    def _solutions(self, pose: FloatArray, dof: int, segment: int, fraction: float) -> FloatArray:
        try:
            raw = self.kinematics.ik_solutions(pose)
        except UnreachablePoseError as exc:
            raise self._error(
                segment, fraction, "unreachable", f"the line leaves the workspace ({exc})"
            ) from exc
        sols = np.asarray(raw, dtype=np.float64)
        if sols.size == 0:
            raise self._error(
                segment, fraction, "unreachable", "the line leaves the workspace (no IK solution)"
            )
        if sols.ndim == 1:
            sols = sols[None, :]
        if sols.ndim != 2 or sols.shape[1] != dof:
            raise ShapeError(
                f"ik_solutions must return shape (K, {dof}), got {sols.shape}",
                received=sols.shape,
                expected=("K", dof),
            )
        sols = sols[np.all(np.isfinite(sols), axis=1)]
        if sols.shape[0] == 0:
            raise self._error(
                segment, fraction, "unreachable", "IK returned only non-finite values"
            )
        return sols

    def _track(
        self,
        line: _Line,
        fraction: float,
        previous: FloatArray,
        limits: JointLimits,
        segment: int,
    ) -> FloatArray:
        """IK solution at ``fraction`` of ``line`` closest to ``previous`` (n,) [rad].

        Raises:
            InterpolationError: No solution, a jump above ``jump_threshold`` or (when
                checked) a solution outside the position limits.
        """
        sols = self._solutions(line.pose(fraction), previous.shape[0], segment, fraction)
        if self.wrap_angles:
            sols = sols + _TWO_PI * np.round((previous - sols) / _TWO_PI)
        dist = np.max(np.abs(sols - previous), axis=1)
        best = int(np.argmin(dist))
        if dist[best] > self.jump_threshold:
            raise self._error(
                segment,
                fraction,
                "branch_change",
                f"the nearest IK solution jumps by {dist[best]:.3f} rad > "
                f"{self.jump_threshold:g} rad (IK branch change or singularity crossing)",
                jump=float(dist[best]),
            )
        q: FloatArray = sols[best]
        if self.check_position_limits:
            bad = limits.violations(q)
            if bad:
                raise self._error(
                    segment,
                    fraction,
                    "joint_limits",
                    f"joints {[i + 1 for i in bad]} leave their position limits",
                    joints=bad,
                )
        return q

    def plan(self, waypoints: FloatArray, limits: JointLimits) -> CartesianSegmentPlan:
        """Track each flange line on the fine grid and time it at the velocity limits.

        Raises:
            InterpolationError: A line leaves the workspace, crosses a singularity or
                changes IK branch, or ends on another IK branch than the next waypoint.
        """
        n_seg = waypoints.shape[0] - 1
        poses = [
            as_transform(self.kinematics.flange_pose(q), f"flange pose of waypoint {j}")
            for j, q in enumerate(waypoints)
        ]
        grid = np.linspace(0.0, 1.0, self.fine_steps + 1)
        durations = np.zeros(n_seg)
        fine_f: list[FloatArray] = []
        fine_q: list[FloatArray] = []
        lines: list[_Line | None] = []
        for j in range(n_seg):
            q_start, q_end = waypoints[j], waypoints[j + 1]
            if np.array_equal(q_start, q_end):
                lines.append(None)
                fine_f.append(grid[:1])
                fine_q.append(q_start[None, :])
                continue
            line = _Line(
                p0=poses[j][:3, 3],
                dp=poses[j + 1][:3, 3] - poses[j][:3, 3],
                r0=poses[j][:3, :3],
                r1=poses[j + 1][:3, :3],
            )
            track = np.empty((grid.shape[0], waypoints.shape[1]))
            track[0] = q_start
            for k in range(1, grid.shape[0]):
                track[k] = self._track(line, float(grid[k]), track[k - 1], limits, j)
            self._check_end(track[-1], q_end, j)
            slopes = np.diff(track, axis=0) / np.diff(grid)[:, None]  # (S, n) [rad]
            peak = np.max(np.abs(slopes), axis=0)
            if slopes.shape[0] > 1:
                peak = peak + np.max(np.abs(np.diff(slopes, axis=0)), axis=0)
            durations[j] = float(np.max(peak / limits.velocity))
            lines.append(line)
            fine_f.append(grid)
            fine_q.append(track)
        return CartesianSegmentPlan(
            waypoints=waypoints,
            durations=durations,
            fine_fractions=tuple(fine_f),
            fine_q=tuple(fine_q),
            interpolator=self,
            limits=limits,
            lines=tuple(lines),
        )

    def _check_end(self, tracked: FloatArray, waypoint: FloatArray, segment: int) -> None:
        wrapped = np.abs(_joint_distance(tracked, waypoint, self.wrap_angles))
        if float(np.max(wrapped)) > self.branch_tolerance:
            joints = [int(i) + 1 for i in np.flatnonzero(wrapped > self.branch_tolerance)]
            raise self._error(
                segment,
                1.0,
                "other_branch",
                f"waypoint {segment + 1} is on another IK branch than the end of the line "
                f"(joints {joints} differ by up to {float(np.max(wrapped)):.3g} rad)",
                joints=joints,
            )
        plain = np.abs(tracked - waypoint)
        if float(np.max(plain)) > self.branch_tolerance:
            joints = [int(i) + 1 for i in np.flatnonzero(plain > self.branch_tolerance)]
            raise self._error(
                segment,
                1.0,
                "full_turn",
                f"the line reaches waypoint {segment + 1} with joints {joints} a multiple of "
                "2 pi away from the waypoint's values",
                joints=joints,
            )
