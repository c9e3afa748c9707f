"""Common interface of the interpolators and the sampling rule they share.

The sampled :class:`Trajectory` they return lives in :mod:`visway.trajectory.sampled`
(re-exported here).

A robot controller receives sparse waypoints and interpolates between them itself; the
interpolators here reproduce that interpolation as a continuous-time curve ``q(t)`` and
sample it at the camera frame rate.

Sampling rule (shared by every interpolator through :class:`PiecewiseInterpolator`):
segment ``j`` (waypoint ``j`` -> ``j + 1``) starts at the global time ``T_j`` (the sum
of the previous segment durations) and is sampled on its own local grid
``T_j + k / fps`` for ``k = 0, 1, ...`` while ``k / fps < D_j`` (``D_j`` its duration;
grid points closer than ``1e-13`` s to the segment end are dropped, they would duplicate
the next waypoint). The final sample is the exact final time ``T`` with the last
waypoint. Hence every waypoint is a sample (``q[waypoint_indices[j]] == waypoints[j]``
exactly), consecutive samples are at most ``1 / fps`` apart (+1e-13 s, plus the
resolution of float64 times for very long motions: ~1e-11 s at 1e5 s), the grid
restarts at each waypoint, and the samples at ``fps`` are a subset (up to rounding of
``k / fps``) of the samples at ``10 * fps``. A segment between two identical waypoints
has duration 0 and contributes no sample: both waypoints share one sample index.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from numbers import Real
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from visway._limits import MAX_SAMPLES
from visway.errors import InterpolationError, InvalidInputError, ShapeError
from visway.kinematics.limits import JointLimits
from visway.trajectory.sampled import FloatArray, IntArray, Trajectory

__all__ = [
    "MAX_SAMPLES",
    "FloatArray",
    "IntArray",
    "Interpolator",
    "PiecewiseInterpolator",
    "SegmentPlan",
    "Trajectory",
    "validate_fps",
    "validate_times",
    "validate_waypoints",
]

#: Grid points closer than this to a segment end [s] are dropped (they duplicate the waypoint).
_TIME_EPS = 1e-13

#: Tolerance [s] accepted on query times just outside ``[0, duration]`` (clipped).
_TIME_QUERY_TOLERANCE = 1e-9


@runtime_checkable
class Interpolator(Protocol):
    """What every interpolator offers: a name, sampling at a frame rate, and evaluation.

    ``sample`` at any positive ``fps`` samples the same continuous-time curve, and
    ``position`` evaluates that curve at arbitrary times.
    """

    @property
    def name(self) -> str:
        """Registry name of the interpolation (e.g. ``"joint_linear"``)."""
        ...

    def sample(self, waypoints: ArrayLike, limits: JointLimits, fps: float) -> Trajectory:
        """Interpolate the waypoints and sample the motion at ``fps``.

        Args:
            waypoints: Joint waypoints [rad], shape (M, n), M >= 2, n == ``limits.dof``.
            limits: Joint limits; velocity [rad/s] and acceleration [rad/s^2] are used.
            fps: Sampling rate [1/s], finite and > 0.

        Returns:
            The sampled :class:`Trajectory`.
        """
        ...

    def position(self, waypoints: ArrayLike, limits: JointLimits, times: ArrayLike) -> FloatArray:
        """Evaluate the interpolated motion at arbitrary times.

        Args:
            waypoints: Joint waypoints [rad], shape (M, n).
            limits: Joint limits.
            times: Query times [s], shape (K,), within ``[0, duration]``.

        Returns:
            Joint values [rad], shape (K, n).
        """
        ...


class SegmentPlan(Protocol):
    """The continuous-time motion an interpolator plans through validated waypoints."""

    @property
    def durations(self) -> FloatArray:
        """Duration [s] of each segment, shape (M - 1,), finite and >= 0."""
        ...

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad], shape (K, n), inside one segment.

        Args:
            segment: Segment index ``j`` (waypoint ``j`` -> ``j + 1``).
            local_times: Times [s] since the segment start, shape (K,), sorted ascending,
                in ``(0, durations[j]]`` (may exceed it by rounding; clip).
        """
        ...


def validate_waypoints(waypoints: ArrayLike, limits: JointLimits) -> FloatArray:
    """Check and convert waypoints.

    Args:
        waypoints: Array-like of shape (M, n) [rad], M >= 2, n == ``limits.dof``.
        limits: The joint limits the waypoints must match in size.

    Returns:
        A float64 copy of shape (M, n).

    Raises:
        InvalidInputError: Non-numeric or non-finite values, or ``limits`` is not a
            :class:`JointLimits`.
        ShapeError: Wrong shape.
    """
    if not isinstance(limits, JointLimits):
        raise InvalidInputError(
            f"limits must be a JointLimits, got {type(limits).__name__}",
            received=type(limits).__name__,
            expected="JointLimits",
        )
    try:
        arr = np.array(waypoints, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            "waypoints must be a numeric (M, n) array",
            received=repr(waypoints)[:200],
            expected="numbers",
        ) from exc
    expected = ("M >= 2", limits.dof)
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] != limits.dof:
        raise ShapeError(
            f"waypoints must have shape (M >= 2, {limits.dof}), got {arr.shape}",
            received=arr.shape,
            expected=expected,
        )
    if not np.all(np.isfinite(arr)):
        bad = [int(i) for i in np.flatnonzero(~np.all(np.isfinite(arr), axis=1))]
        raise InvalidInputError(
            f"waypoints must be finite; rows {bad} are not",
            received=arr.tolist(),
            expected="finite values",
        )
    return arr


def validate_fps(fps: float) -> float:
    """Check a sampling rate [1/s]: a real number, finite and > 0."""
    if type(fps) is float and 0.0 < fps < math.inf:
        return fps  # the common case, without the abstract-class check
    if isinstance(fps, bool) or not isinstance(fps, Real):
        raise InvalidInputError(
            f"fps must be a real number, got {fps!r}", received=repr(fps), expected="float > 0"
        )
    value = float(fps)
    if not math.isfinite(value) or value <= 0.0:
        raise InvalidInputError(
            f"fps must be finite and > 0, got {value}", received=value, expected="finite > 0"
        )
    return value


def validate_times(times: ArrayLike, duration: float) -> FloatArray:
    """Check query times [s]: shape (K,), finite, within ``[0, duration]``.

    Times outside by less than 1e-9 s are clipped.

    Raises:
        InvalidInputError: Non-numeric, non-finite or out-of-range times.
        ShapeError: Not one-dimensional.
    """
    try:
        arr = np.array(times, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            "times must be numeric", received=repr(times)[:200], expected="numbers"
        ) from exc
    if arr.ndim != 1:
        raise ShapeError(
            f"times must have shape (K,), got {arr.shape}", received=arr.shape, expected="(K,)"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError("times must be finite", received=arr.tolist(), expected="finite")
    if arr.size and (
        arr.min() < -_TIME_QUERY_TOLERANCE or arr.max() > duration + _TIME_QUERY_TOLERANCE
    ):
        raise InvalidInputError(
            f"times must lie in [0, {duration}] s, got [{arr.min()}, {arr.max()}]",
            received=(float(arr.min()), float(arr.max())),
            expected=(0.0, duration),
        )
    out: FloatArray = np.clip(arr, 0.0, duration)
    return out


def _segment_starts(durations: FloatArray) -> FloatArray:
    """Start time of each waypoint (M,), accumulated sequentially (monotone rounding)."""
    starts = np.empty(durations.shape[0] + 1)
    acc = 0.0
    starts[0] = 0.0
    for j, d in enumerate(durations.tolist()):
        acc = acc + d
        starts[j + 1] = acc
    return starts


class PiecewiseInterpolator(ABC):
    """Base of the interpolators: a :class:`SegmentPlan` plus the shared sampling rule.

    Subclasses set ``name`` and implement :meth:`plan`; :meth:`sample` and
    :meth:`position` validate the inputs and evaluate the plan.
    """

    name: str
    #: :meth:`plan` takes non-finite waypoints without raising and then gives a non-finite
    #: duration, so the fast path of :meth:`checked_plan` need not sum the waypoints (the
    #: durations' check sends such waypoints to the full checks, which name the error).
    _durations_flag_non_finite: ClassVar[bool] = False

    @abstractmethod
    def plan(self, waypoints: FloatArray, limits: JointLimits) -> SegmentPlan:
        """Plan the continuous-time motion through already validated waypoints.

        Args:
            waypoints: Joint waypoints [rad], shape (M, n), finite, M >= 2.
            limits: Joint limits matching n.

        Returns:
            The segment durations and an evaluator of the motion inside each segment.
        """

    def _checked_plan(self, wp: FloatArray, limits: JointLimits) -> tuple[SegmentPlan, FloatArray]:
        plan = self.plan(wp, limits)
        durations = np.asarray(plan.durations, dtype=np.float64)
        if durations.shape != (wp.shape[0] - 1,) or not np.all(np.isfinite(durations)):
            raise InterpolationError(
                f"{self.name}: the segment durations are not finite "
                "(waypoints or limits too extreme)",
                received=durations.tolist(),
                expected=f"{wp.shape[0] - 1} finite durations >= 0",
            )
        if np.any(durations < 0.0):
            raise InterpolationError(
                f"{self.name}: negative segment duration",
                received=durations.tolist(),
                expected=">= 0",
            )
        return plan, durations

    def checked_plan(
        self, waypoints: ArrayLike, limits: JointLimits
    ) -> tuple[FloatArray, SegmentPlan, FloatArray]:
        """The validated waypoints (M, n), their plan and its durations (M - 1,) [s].

        The checks of :meth:`sample`, without sampling. A float64 (M, n) array whose sum and
        durations' sum are finite, with durations ``>= 0``, passes them all (one reduction
        each, no copy: a per-motion cost of the certificate; no sum of the waypoints where
        their durations already flag a non-finite one); anything else goes through them one
        by one, with their errors.

        Raises:
            ShapeError: Waypoints of the wrong shape.
            InvalidInputError: Non-finite waypoints.
            InterpolationError: Durations that are not finite or negative.
        """
        wp = waypoints
        if (
            isinstance(wp, np.ndarray)
            and wp.dtype == np.float64
            and wp.ndim == 2
            and wp.shape[0] >= 2
            and isinstance(limits, JointLimits)
            and wp.shape[1] == limits.dof
            and (self._durations_flag_non_finite or math.isfinite(float(wp.sum())))
        ):
            plan = self.plan(wp, limits)
            durations = np.asarray(plan.durations, dtype=np.float64)
            if durations.shape == (wp.shape[0] - 1,):
                values = durations.tolist()  # a few floats: Python's reductions are cheaper
                if math.isfinite(sum(values)) and min(values) >= 0.0:
                    return wp, plan, durations
        wp = validate_waypoints(waypoints, limits)
        plan, durations = self._checked_plan(wp, limits)
        return wp, plan, durations

    def sample(self, waypoints: ArrayLike, limits: JointLimits, fps: float) -> Trajectory:
        """Interpolate the waypoints and sample the motion (see the module sampling rule).

        Args:
            waypoints: Joint waypoints [rad], shape (M, n), M >= 2, n == ``limits.dof``.
            limits: Joint limits; velocity [rad/s] and acceleration [rad/s^2] are used.
            fps: Sampling rate [1/s], finite and > 0.

        Returns:
            The sampled :class:`Trajectory`; ``q[waypoint_indices] == waypoints`` exactly.

        Raises:
            ShapeError: Waypoints of the wrong shape.
            InvalidInputError: Non-finite waypoints, bad ``fps``.
            InterpolationError: The motion cannot be produced (or needs more than
                :data:`MAX_SAMPLES` samples).
        """
        wp = validate_waypoints(waypoints, limits)
        rate = validate_fps(fps)
        plan, durations = self._checked_plan(wp, limits)
        starts = _segment_starts(durations)
        n_way = wp.shape[0]
        wp_idx = np.empty(n_way, dtype=np.int64)
        t_parts: list[FloatArray] = []
        q_parts: list[FloatArray] = []
        count = 0
        for j in range(n_way - 1):
            wp_idx[j] = count
            dur = float(durations[j])
            if dur == 0.0:
                if np.array_equal(wp[j], wp[j + 1]):
                    continue
                local = np.zeros(1)
            else:
                n_grid = math.ceil(dur * rate) + 1
                if count + n_grid > MAX_SAMPLES:
                    raise InterpolationError(
                        f"{self.name}: the trajectory needs more than {MAX_SAMPLES} samples "
                        f"(duration {starts[-1]:.6g} s at {rate:g} fps)",
                        received=float(starts[-1]),
                        expected=f"at most {MAX_SAMPLES} samples",
                    )
                grid = np.arange(n_grid) / rate
                keep = grid < dur - _TIME_EPS
                keep[0] = True
                local = grid[keep]
            q_seg = np.empty((local.shape[0], wp.shape[1]))
            q_seg[0] = wp[j]
            if local.shape[0] > 1:
                q_seg[1:] = plan.evaluate(j, local[1:])
            t_parts.append(starts[j] + local)
            q_parts.append(q_seg)
            count += local.shape[0]
        wp_idx[n_way - 1] = count
        t_parts.append(np.array([starts[-1]]))
        q_parts.append(wp[-1:].copy())
        return Trajectory(
            t=np.concatenate(t_parts),
            q=np.concatenate(q_parts, axis=0),
            waypoint_indices=wp_idx,
            interpolation=self.name,
        )

    def duration(self, waypoints: ArrayLike, limits: JointLimits) -> float:
        """Total duration [s] of the motion through the waypoints (independent of fps)."""
        wp = validate_waypoints(waypoints, limits)
        _, durations = self._checked_plan(wp, limits)
        return float(_segment_starts(durations)[-1])

    def position(self, waypoints: ArrayLike, limits: JointLimits, times: ArrayLike) -> FloatArray:
        """Evaluate the same continuous-time motion as :meth:`sample` at arbitrary times.

        Args:
            waypoints: Joint waypoints [rad], shape (M, n), M >= 2, n == ``limits.dof``.
            limits: Joint limits.
            times: Query times [s], shape (K,), any order, within ``[0, duration]``.

        Returns:
            Joint values [rad], shape (K, n); exactly the waypoint at waypoint times.

        Raises:
            ShapeError: Waypoints or times of the wrong shape.
            InvalidInputError: Non-finite inputs or times out of range.
            InterpolationError: The motion cannot be produced.
        """
        wp = validate_waypoints(waypoints, limits)
        plan, durations = self._checked_plan(wp, limits)
        starts = _segment_starts(durations)
        total = float(starts[-1])
        tq = validate_times(times, total)
        n_way = wp.shape[0]
        out = np.empty((tq.shape[0], wp.shape[1]))
        seg = np.clip(np.searchsorted(starts[:-1], tq, side="right") - 1, 0, n_way - 2)
        local = tq - starts[seg]
        at_end = tq >= total
        at_start = ~at_end & (local <= 0.0)
        out[at_end] = wp[-1]
        out[at_start] = wp[seg[at_start]]
        inside = ~(at_end | at_start)
        for j in np.unique(seg[inside]).tolist():
            rows = np.flatnonzero(inside & (seg == j))
            order = np.argsort(local[rows], kind="stable")
            out[rows[order]] = plan.evaluate(int(j), local[rows[order]])
        return out
