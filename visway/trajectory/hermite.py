"""Cubic Hermite spline through all waypoints (Catmull-Rom tangents), uniformly time-scaled."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from visway.errors import InterpolationError
from visway.kinematics.limits import JointLimits
from visway.trajectory.base import FloatArray, PiecewiseInterpolator
from visway.trajectory.joint_linear import joint_linear_durations

__all__ = ["HermiteInterpolator", "HermiteSegmentPlan", "catmull_rom_tangents", "hermite_peaks"]


def catmull_rom_tangents(waypoints: FloatArray, durations: FloatArray) -> FloatArray:
    """Finite-difference tangents [rad/s] at the waypoints, shape (M, n).

    Interior waypoint ``j``: ``(q[j+1] - q[j-1]) / (h[j-1] + h[j])`` (non-uniform
    Catmull-Rom). The first and last tangent are zero, and so is the tangent at both ends
    of a zero-duration segment (a repeated waypoint is a stop).

    Args:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations ``h`` [s], shape (M - 1,).
    """
    tangents = np.zeros_like(waypoints)
    if waypoints.shape[0] > 2:
        span = durations[:-1] + durations[1:]
        stop = (durations[:-1] == 0.0) | (durations[1:] == 0.0)
        safe = np.where(stop, 1.0, span)
        diff = waypoints[2:] - waypoints[:-2]
        tangents[1:-1] = np.where(stop[:, None], 0.0, diff / safe[:, None])
    return tangents


def hermite_peaks(
    waypoints: FloatArray, durations: FloatArray, tangents: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact peak joint speed and acceleration of each cubic segment.

    On segment ``j`` with ``u = t / h`` the velocity is the quadratic
    ``a u^2 + b u + c`` with ``a = -6 d / h + 3 (m0 + m1)``, ``b = 6 d / h - 4 m0 - 2 m1``,
    ``c = m0`` (``d = q1 - q0``), and the acceleration ``(2 a u + b) / h`` is linear, so the
    peaks are at the ends or at the vertex of the quadratic.

    Args:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations [s], shape (M - 1,).
        tangents: Waypoint velocities [rad/s], shape (M, n).

    Returns:
        ``(peak_speed, peak_acceleration)`` [rad/s], [rad/s^2], both (M - 1, n); zero for
        a zero-duration segment.
    """
    moving = durations > 0.0
    h = np.where(moving, durations, 1.0)[:, None]
    slope = np.diff(waypoints, axis=0) / h
    m0 = tangents[:-1]
    m1 = tangents[1:]
    a = -6.0 * slope + 3.0 * (m0 + m1)
    b = 6.0 * slope - 4.0 * m0 - 2.0 * m1
    with np.errstate(divide="ignore", invalid="ignore"):
        u_star = np.where(a != 0.0, -b / (2.0 * a), -1.0)
    interior = (u_star > 0.0) & (u_star < 1.0)
    u_in = np.where(interior, u_star, 0.0)
    v_star = np.where(interior, np.abs((a * u_in + b) * u_in + m0), 0.0)
    speed = np.maximum(np.maximum(np.abs(m0), np.abs(m1)), v_star)
    accel = np.maximum(np.abs(b), np.abs(2.0 * a + b)) / h
    speed = np.where(moving[:, None], speed, 0.0)
    accel = np.where(moving[:, None], accel, 0.0)
    return speed, accel


@dataclass(frozen=True)
class HermiteSegmentPlan:
    """A C1 cubic Hermite spline.

    Attributes:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations [s], shape (M - 1,).
        tangents: Joint velocities [rad/s] at the waypoints, shape (M, n).
    """

    waypoints: FloatArray
    durations: FloatArray
    tangents: FloatArray

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad] (K, n) at ``local_times`` (K,) [s] into ``segment``."""
        h = float(self.durations[segment])
        u = np.clip(local_times / h, 0.0, 1.0)[:, None]
        q0 = self.waypoints[segment]
        q1 = self.waypoints[segment + 1]
        m0 = self.tangents[segment] * h
        m1 = self.tangents[segment + 1] * h
        u2 = u * u
        u3 = u2 * u
        out: FloatArray = (
            (2.0 * u3 - 3.0 * u2 + 1.0) * q0
            + (u3 - 2.0 * u2 + u) * m0
            + (-2.0 * u3 + 3.0 * u2) * q1
            + (u3 - u2) * m1
        )
        return out


class HermiteInterpolator(PiecewiseInterpolator):
    """Cubic Hermite spline through all waypoints without stopping at interior ones.

    Segment times start as the joint-linear durations (``max_i |dq_i| / vmax_i``);
    tangents are Catmull-Rom finite differences over those times, zero at the first and
    last waypoint (and around repeated waypoints). The whole timing is then stretched by
    one factor ``lambda >= 1`` (durations times ``lambda``, tangents divided by it) so
    that the analytically computed peak joint speed and acceleration respect the limits:
    ``lambda = max(1, max(speed / vmax), sqrt(max(accel / amax)))``.

    With two waypoints this is the cubic with zero end velocities. Note: the spline may
    overshoot the waypoints between them (position limits are not checked), and one very
    short segment between long ones forces a large stretch of the whole motion (the
    tangents at its ends come from the neighbours, so the short segment needs a large
    acceleration): e.g. a 1e-9 rad segment between 1 rad ones stretches a few-second
    motion to about a day.

    Raises:
        InterpolationError: (from :meth:`plan`) the needed stretch is not finite.
    """

    name = "hermite"

    def plan(self, waypoints: FloatArray, limits: JointLimits) -> HermiteSegmentPlan:
        """Spline through the waypoints with the uniform stretch applied."""
        durations = joint_linear_durations(waypoints, limits)
        tangents = catmull_rom_tangents(waypoints, durations)
        with np.errstate(over="ignore"):
            speed, accel = hermite_peaks(waypoints, durations, tangents)
            ratio_v = float(np.max(speed / limits.velocity, initial=0.0))
            ratio_a = float(np.max(accel / limits.acceleration, initial=0.0))
        stretch = max(1.0, ratio_v, math.sqrt(ratio_a))
        if not math.isfinite(stretch):
            raise InterpolationError(
                "hermite: a segment is too short for its neighbours' tangents; the uniform "
                "time stretch needed to respect the acceleration limits is not finite",
                received=durations.tolist(),
                expected="segments long enough for a finite stretch",
            )
        return HermiteSegmentPlan(waypoints, durations * stretch, tangents / stretch)
