"""Joint-by-joint interpolation: within a segment one joint moves at a time."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from visway.errors import InvalidInputError
from visway.kinematics.limits import JointLimits
from visway.trajectory.base import FloatArray, IntArray, PiecewiseInterpolator

__all__ = ["JointSequentialInterpolator", "SequentialSegmentPlan"]


@dataclass(frozen=True)
class SequentialSegmentPlan:
    """Segments in which the joints move one after the other at their velocity limit.

    Attributes:
        waypoints: Joint waypoints [rad], shape (M, n).
        durations: Segment durations [s], shape (M - 1,).
        move_start: Time [s] into each segment at which each joint starts, shape (M - 1, n).
        move_end: Time [s] into each segment at which each joint stops, shape (M - 1, n);
            the end of one joint is exactly the start of the next in the order, so at
            most one joint is strictly between its start and end values at any time.
    """

    waypoints: FloatArray
    durations: FloatArray
    move_start: FloatArray
    move_end: FloatArray

    def evaluate(self, segment: int, local_times: FloatArray) -> FloatArray:
        """Joint values [rad] (K, n) at ``local_times`` (K,) [s] into ``segment``.

        Joints that have not started are exactly at the segment start, joints that have
        finished exactly at the segment end.
        """
        q0 = self.waypoints[segment]
        q1 = self.waypoints[segment + 1]
        start = self.move_start[segment][None, :]
        end = self.move_end[segment][None, :]
        t = local_times[:, None]
        length = end - start
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.clip((t - start) / np.where(length > 0.0, length, 1.0), 0.0, 1.0)
        moving = q0 + frac * (q1 - q0)
        out: FloatArray = np.where(t >= end, q1, np.where(t <= start, q0, moving))
        return out


class JointSequentialInterpolator(PiecewiseInterpolator):
    """Joint-by-joint motion: in each segment joint ``order[0]`` moves alone, then ``order[1]``...

    Each joint moves at constant velocity equal to its limit; a joint that does not move
    in a segment takes no time. The segment duration is ``sum_i |dq_i| / vmax_i``.

    Args:
        order: Order in which the joints move (0-based indices, a permutation of
            ``0..n-1``); ``None`` for ``0, 1, ..., n-1``.

    Raises:
        InvalidInputError: ``order`` has repeated or negative entries or non-integers
            (checked against n at sampling time too).
    """

    name = "joint_sequential"

    def __init__(self, order: Sequence[int] | None = None) -> None:
        if order is None:
            self.order: tuple[int, ...] | None = None
            return
        items = tuple(order)
        if not all(isinstance(i, int | np.integer) and not isinstance(i, bool) for i in items):
            raise InvalidInputError(
                f"order must contain joint indices (int), got {items!r}",
                received=repr(items),
                expected="a permutation of 0..n-1",
            )
        ints = tuple(int(i) for i in items)
        if sorted(ints) != list(range(len(ints))):
            raise InvalidInputError(
                f"order must be a permutation of 0..{len(ints) - 1}, got {list(ints)}",
                received=list(ints),
                expected=f"a permutation of 0..{len(ints) - 1}",
            )
        self.order = ints

    def order_for(self, dof: int) -> IntArray:
        """The joint order (0-based, (dof,)) for an arm of ``dof`` joints.

        Raises:
            InvalidInputError: The order given at construction has another length.
        """
        if self.order is None:
            return np.arange(dof, dtype=np.int64)
        if len(self.order) != dof:
            raise InvalidInputError(
                f"order has {len(self.order)} joints but the waypoints have {dof}",
                received=list(self.order),
                expected=f"a permutation of 0..{dof - 1}",
            )
        return np.array(self.order, dtype=np.int64)

    def plan(self, waypoints: FloatArray, limits: JointLimits) -> SequentialSegmentPlan:
        """Per-joint move windows in each segment; see :class:`SequentialSegmentPlan`."""
        order = self.order_for(waypoints.shape[1])
        move = np.abs(np.diff(waypoints, axis=0)) / limits.velocity  # (M-1, n)
        end_ordered = np.cumsum(move[:, order], axis=1)
        start_ordered = np.zeros_like(end_ordered)
        start_ordered[:, 1:] = end_ordered[:, :-1]
        start = np.empty_like(move)
        end = np.empty_like(move)
        start[:, order] = start_ordered
        end[:, order] = end_ordered
        return SequentialSegmentPlan(waypoints, end_ordered[:, -1].copy(), start, end)
