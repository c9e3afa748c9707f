"""Synchronised trapezoidal velocity profile (linear segment with parabolic blends)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visway.kinematics.limits import JointLimits
from visway.trajectory.base import FloatArray, PiecewiseInterpolator

__all__ = ["LSPBInterpolator", "LSPBSegmentPlan", "lspb_timing"]


def lspb_timing(waypoints: FloatArray, limits: JointLimits) -> tuple[FloatArray, FloatArray]:
    """Time-optimal synchronised trapezoid per segment.

    With ``s`` in [0, 1] the path parameter, ``s_dot <= 1 / tv`` and
    ``s_ddot <= 1 / ta`` where ``tv = max_i |dq_i| / vmax_i`` [s] and
    ``ta = max_i |dq_i| / amax_i`` [s^2] (i.e. ``s_dot_max = min_i vmax_i / |dq_i|`` and
    ``s_ddot_max = min_i amax_i / |dq_i|``). If ``ta >= tv^2`` the cruise speed is not
    reached (triangle profile, duration ``2 sqrt(ta)``, blend time ``sqrt(ta)``); otherwise
    the blend time is ``ta / tv`` and the duration ``tv + ta / tv``.

    Args:
        waypoints: Joint waypoints [rad], shape (M, n).
        limits: Joint limits; velocity [rad/s] and acceleration [rad/s^2] are used.

    Returns:
        ``(durations, blend_times)`` [s], both of shape (M - 1,); zero for a zero-length
        segment.
    """
    dq = np.abs(np.diff(waypoints, axis=0))
    tv = np.max(dq / limits.velocity, axis=1)
    ta = np.max(dq / limits.acceleration, axis=1)
    moving = tv > 0.0
    safe_tv = np.where(moving, tv, 1.0)
    triangle = ta >= tv * tv
    blend = np.where(triangle, np.sqrt(ta), ta / safe_tv)
    duration = np.where(triangle, 2.0 * blend, tv + blend)
    blend = np.where(moving, blend, 0.0)
    duration = np.where(moving, duration, 0.0)
    return duration, blend


@dataclass(frozen=True)
class LSPBSegmentPlan:
    """Straight joint-space segments ``q0 + dq * s(t)`` with trapezoidal ``s_dot``.

    Attributes:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations ``T`` [s], shape (M - 1,).
        blend_times: Acceleration (= deceleration) phase ``tb`` [s], shape (M - 1,),
            ``tb <= T / 2`` (equality: triangle profile).
    """

    waypoints: FloatArray
    durations: FloatArray
    blend_times: FloatArray

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad] (K, n) at ``local_times`` (K,) [s] into ``segment``.

        ``s = t^2 / (2 tb (T - tb))`` while accelerating, ``(t - tb / 2) / (T - tb)``
        while cruising and ``1 - (T - t)^2 / (2 tb (T - tb))`` while decelerating.
        """
        q0 = self.waypoints[segment]
        dq = self.waypoints[segment + 1] - q0
        total = float(self.durations[segment])
        tb = float(self.blend_times[segment])
        cruise = total - tb  # = tv for a trapezoid, = tb for a triangle
        t = np.clip(local_times, 0.0, total)
        denom = 2.0 * tb * cruise
        if denom <= 0.0:  # acceleration phase below float resolution: pure cruise
            s = t / total
        else:
            accel = t * t / denom
            rest = total - t
            decel = 1.0 - rest * rest / denom
            linear = (t - 0.5 * tb) / cruise
            s = np.where(t <= tb, accel, np.where(t >= cruise, decel, linear))
        out: FloatArray = q0 + s[:, None] * dq
        return out


class LSPBInterpolator(PiecewiseInterpolator):
    """Synchronised trapezoidal velocity per segment, stopping at every waypoint.

    ``q(t) = q0 + dq * s(t)``: all joints stay on the straight joint-space segment and
    the slowest joint (in velocity or acceleration) is at its limit.
    """

    name = "lspb"

    def plan(self, waypoints: FloatArray, limits: JointLimits) -> LSPBSegmentPlan:
        """Trapezoid timing per segment; see :func:`lspb_timing`."""
        durations, blends = lspb_timing(waypoints, limits)
        return LSPBSegmentPlan(waypoints, durations, blends)
