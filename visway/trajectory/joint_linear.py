"""Simultaneous joint-space linear interpolation at constant velocity."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visway import _kernels
from visway.errors import ShapeError
from visway.kinematics.limits import JointLimits
from visway.trajectory.base import FloatArray, PiecewiseInterpolator

__all__ = [
    "JointLinearInterpolator",
    "LinearSegmentPlan",
    "joint_linear_durations",
    "joint_linear_durations_reference",
]


def joint_linear_durations(waypoints: FloatArray, limits: JointLimits) -> FloatArray:
    """Duration [s] of each segment at the slowest joint's full speed.

    One kernel call (``_kernels.joint_linear_durations``);
    :func:`joint_linear_durations_reference` is its NumPy twin.

    Args:
        waypoints: Joint waypoints [rad], shape (M, n), n >= 1.
        limits: Joint limits; ``velocity`` (n,) [rad/s] is used.

    Returns:
        ``max_i |q[j+1, i] - q[j, i]| / vmax_i`` per segment, shape (M - 1,).

    Raises:
        ShapeError: ``waypoints`` is not (M, n) with ``n = limits.dof >= 1`` (the kernel
            reads every joint of every row).
    """
    wp = np.asarray(waypoints, dtype=np.float64)
    n = limits.velocity.shape[0]
    if wp.ndim != 2 or wp.shape[1] != n or n == 0:
        raise ShapeError(
            f"waypoints must have shape (M, {n}) with at least one joint, got {wp.shape}",
            received=wp.shape,
            expected=f"(M, {n}), {n} >= 1",
        )
    return _kernels.joint_linear_durations(wp, limits.velocity)


def joint_linear_durations_reference(waypoints: FloatArray, limits: JointLimits) -> FloatArray:
    """The plain NumPy twin of :func:`joint_linear_durations` (the same values, NaN included)."""
    dq = np.abs(waypoints[1:] - waypoints[:-1])
    out: FloatArray = (dq / limits.velocity).max(axis=1)
    return out


@dataclass(frozen=True)
class LinearSegmentPlan:
    """Straight joint-space segments ``q0 + (q1 - q0) * s(t / D)``, here with ``s(u) = u``.

    Attributes:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations [s], shape (M - 1,).
    """

    waypoints: FloatArray
    durations: FloatArray

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad] (K, n) at ``local_times`` (K,) [s] into ``segment``."""
        q0 = self.waypoints[segment]
        dq = self.waypoints[segment + 1] - q0
        u = np.clip(local_times / self.durations[segment], 0.0, 1.0)
        out: FloatArray = q0 + u[:, None] * dq
        return out

    def time_at(self, segment: int, fraction: float) -> float:
        """Local time [s] at which ``segment`` has covered ``fraction`` (0 to 1) of its line."""
        return float(fraction * self.durations[segment])


class JointLinearInterpolator(PiecewiseInterpolator):
    """All joints start and stop together and move at constant velocity along each segment.

    The segment duration is set by the joint needing the longest time at its velocity
    limit (``max_i |dq_i| / vmax_i``); acceleration limits are ignored, as controllers of
    this kind treat the motion as constant-velocity (the velocity jumps at waypoints).
    """

    name = "joint_linear"
    # max_i |dq_i| / v_i: every row starts or ends a segment, an infinite or NaN joint makes
    # that segment's |dq_i| infinite or NaN, and the durations kernel keeps a NaN
    _durations_flag_non_finite = True

    def plan(self, waypoints: FloatArray, limits: JointLimits) -> LinearSegmentPlan:
        """Constant-velocity straight segments; see :class:`LinearSegmentPlan`."""
        return LinearSegmentPlan(waypoints, joint_linear_durations(waypoints, limits))
