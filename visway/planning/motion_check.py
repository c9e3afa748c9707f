"""The default visibility guarantee: the margin over the whole continuous motion.

The camera's frames are not synchronised with the motion's start, so any instant of the
interpolated motion can be a frame. A plan is visible only if every vertex stays inside the
image minus the border at *every* instant, and :func:`motion_margin` establishes that:

* ``bound`` (``joint_linear``, ``lspb``, ``quintic``, ``joint_sequential``): between two
  checked instants every joint moves monotonically (a straight joint-space line with a
  monotone time law, or one joint after the other), so the margin anywhere between them is
  bounded from below from either instant by the chain's geometry
  (:mod:`visway.vision.margin_bound`), and the better of the two bounds holds; intervals whose
  bound lies
  more than the tolerance below the smallest checked margin are split (more finely where the
  fall bound is larger) until none is left. The result is a proven lower bound ``M`` on the
  margin at every instant, within the tolerance of the true minimum (``M >= min - tol``).
  The joint-space interpolations run this on the path parameter from the waypoints instead
  (:mod:`visway.planning.path_margin`: one kernel call), unless
  ``MotionCheckOptions(advancement="instants")``; ``cartesian_linear`` always here.
* ``refined_sampling`` (``hermite``, ``cartesian_linear``: their joint paths are not
  monotone between samples, so the bound does not apply): instants start at 10x the frame
  rate and neighbouring instants are split until no margin changes by more than the
  tolerance between them; the reported margin is the smallest checked margin minus the
  tolerance. This is an estimate, not a proof, and is labelled so.

A motion is accepted when the margin so established is ``>= 0``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from visway.kinematics.limits import JointLimits
from visway.planning.motion_types import (
    MAX_ROUNDS,
    MAX_SPLIT,
    MarginBounds,
    MotionCheckOptions,
    MotionMargin,
)
from visway.planning.path_margin import path_margin
from visway.trajectory import Interpolator
from visway.trajectory.base import validate_fps
from visway.typing import FloatArray, IntArray

__all__ = [
    "BOUNDED_INTERPOLATIONS",
    "CARTESIAN_INTERPOLATIONS",
    "CERTIFIABLE_INTERPOLATIONS",
    "MARGIN_METHODS",
    "MarginBounds",
    "MotionCheckOptions",
    "MotionMargin",
    "motion_margin",
]

#: Interpolations whose joints move monotonically between any two instants of a segment.
BOUNDED_INTERPOLATIONS = frozenset({"joint_linear", "lspb", "quintic", "joint_sequential"})
#: Interpolations whose flange follows a known Cartesian path (a line with slerp).
CARTESIAN_INTERPOLATIONS = frozenset({"cartesian_linear"})
#: Interpolations whose motions can be certified (a bound between any two instants).
CERTIFIABLE_INTERPOLATIONS = BOUNDED_INTERPOLATIONS | CARTESIAN_INTERPOLATIONS
#: Added to a Cartesian interval's flange translation [m]: covers the IK residual of the
#: instants (their joints reproduce the path's pose to 1e-10 m and rad, closed-form or numeric).
IK_SLACK_M = 1e-8
#: How a margin was established (recorded in plan files).
MARGIN_METHODS = ("bound", "refined_sampling")
#: The options when none are given (a frozen value, made once: it validates its fields).
_DEFAULT_OPTIONS = MotionCheckOptions()


def motion_margin(
    bounds: MarginBounds,
    interpolator: Interpolator,
    waypoints: FloatArray,
    limits: JointLimits,
    fps: float,
    options: MotionCheckOptions | None = None,
) -> MotionMargin:
    """Establish the margin of the interpolated motion through ``waypoints`` at every instant.

    Args:
        bounds: The margin bound: the kernel
            (:class:`visway.vision.visibility.VisibilityChecker`) or its plain twin
            (:class:`visway.vision.margin_bound.ReferenceBounds`).
        interpolator: The controller's interpolation.
        waypoints: (M, n) joints [rad].
        limits: Joint limits (the interpolator's timing).
        fps: Camera frame rate [1/s]; the first instants are the frames.
        options: Tolerance and limits.

    Returns:
        The established margin.
    """
    opts = options or _DEFAULT_OPTIONS
    validate_fps(fps)
    fast = path_margin(bounds, interpolator, waypoints, limits, opts)
    if fast is not None:
        return fast
    waypoints = np.asarray(waypoints, dtype=np.float64)
    steps = _cartesian_steps(interpolator, waypoints, limits)
    bounded = interpolator.name in BOUNDED_INTERPOLATIONS or steps is not None
    rate = fps if bounded else fps * opts.sampling_factor
    traj = interpolator.sample(waypoints, limits, rate)
    t = np.asarray(traj.t, dtype=np.float64)
    q = np.asarray(traj.q, dtype=np.float64)
    segments = waypoints.shape[0] - 1
    # segment of the interval to the right of each sample
    seg = np.clip(np.searchsorted(traj.waypoint_indices, np.arange(t.size), "right") - 1, 0, None)
    seg = np.minimum(seg, segments - 1).astype(np.int64)
    tol = opts.tolerance_px
    complete = True
    pending = np.zeros(0, dtype=np.int64)
    store = _Instants(t, q, seg, bounds.margin_geometry(q))
    for _ in range(MAX_ROUNDS):
        order = store.order
        t, m = store.t[order], store.geometry[order, 0]
        if bounded:
            if steps is None:
                ends = bounds.margin_lower(store.geometry, store.q, order)
            else:
                ends = bounds.cartesian_lower(store.geometry, order, *steps(t, store.seg[order]))
            lower = np.minimum(ends.max(axis=1), np.minimum(m[:-1], m[1:]))  # ends are instants
            with np.errstate(invalid="ignore"):  # -inf - -inf: a vertex behind, no split
                fall = np.maximum(m[:-1] - ends[:, 0], m[1:] - ends[:, 1])
            split = lower < _floor(float(m.min()), tol, opts.resolve_minimum)
        else:
            lower = np.minimum(m[:-1], m[1:]) - tol
            with np.errstate(invalid="ignore"):  # -inf next to -inf: no split there
                change = np.abs(np.diff(m))
            fall = np.where(np.isfinite(change), change, np.inf)
            split = ~(change <= tol)
        split &= t[1:] - t[:-1] > 1e-12
        if m.size and not (float(m.min()) >= 0.0):
            split[:] = False  # a checked instant already loses the target: that settles it
        if not split.any():
            break
        # conservative advancement: an interval needs its bound to fall by no more than the
        # gap between its ends and the floor (smallest margin - tolerance); the bound shrinks
        # about linearly with the interval, so split into fall / gap pieces
        floor = _floor(float(m.min()), tol, opts.resolve_minimum)
        gap = np.maximum(np.minimum(m[:-1], m[1:]) - floor, tol) if bounded else tol
        want = np.where(np.isfinite(fall), fall / gap, MAX_SPLIT)
        pieces = np.clip(np.ceil(want[split]) + 1, 2, MAX_SPLIT).astype(np.int64)
        if t.size + int(pieces.sum()) > opts.max_instants:
            complete = False
            pending = store.seg[order][np.flatnonzero(split)]
            break
        new_t, owner = _split_times(t, np.flatnonzero(split), pieces)
        new_q = interpolator.position(waypoints, limits, new_t)
        store.add(new_t, new_q, store.seg[order][owner], bounds.margin_geometry(new_q))
    else:
        complete = False
        pending = store.seg[store.order][:-1]
    seg = store.seg[store.order]
    result = _result(bounded, m, lower, t, seg, segments, tol, complete)
    done = np.ones(segments, dtype=bool)
    done[pending] = False
    return result._replace(segment_complete=done)


def _cartesian_steps(
    interpolator: Interpolator, waypoints: FloatArray, limits: JointLimits
) -> Callable[[FloatArray, IntArray], tuple[FloatArray, FloatArray]] | None:
    """For a Cartesian interpolation, the flange's translation and rotation per interval.

    Each segment runs its line at constant speed, ``f = t / D``, so over an interval of
    ``dt`` inside segment ``j`` the flange moves ``dt / D_j |dp_j|`` and turns ``dt / D_j
    theta_j`` (slerp turns at a constant rate about one axis). None for other interpolations.
    """
    if interpolator.name not in CARTESIAN_INTERPOLATIONS:
        return None
    plan = interpolator.plan(waypoints, limits)  # type: ignore[attr-defined]
    length = np.zeros(len(plan.lines))
    angle = np.zeros(len(plan.lines))
    for j, line in enumerate(plan.lines):
        if line is not None:
            length[j] = float(np.linalg.norm(line.dp))
            angle[j] = float(np.linalg.norm(pin.log3(line.r0.T @ line.r1)))
    durations = np.asarray(plan.durations, dtype=np.float64)

    def steps(t: FloatArray, seg: IntArray) -> tuple[FloatArray, FloatArray]:
        owner = seg[:-1]
        span = durations[owner]
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(span > 0.0, np.diff(t) / span, 0.0)
        return share * length[owner] + IK_SLACK_M, share * angle[owner]

    return steps


class _Instants:
    """The checked instants in the order they were added, and their time order."""

    def __init__(self, t: FloatArray, q: FloatArray, seg: IntArray, geometry: FloatArray) -> None:
        self.t, self.q, self.seg, self.geometry = t, q, seg, geometry
        self.order = np.argsort(t, kind="stable")

    def add(self, t: FloatArray, q: FloatArray, seg: IntArray, geometry: FloatArray) -> None:
        self.t = np.concatenate([self.t, t])
        self.q = np.concatenate([self.q, q])
        self.seg = np.concatenate([self.seg, seg])
        self.geometry = np.concatenate([self.geometry, geometry])
        self.order = np.argsort(self.t, kind="stable")


def _floor(checked_min: float, tol: float, resolve_minimum: bool) -> float:
    """The margin every interval's bound must reach.

    The checked minimum less the tolerance, or (not resolving the minimum) zero when the
    checked minimum clears the tolerance.
    """
    floor = checked_min - tol
    return floor if resolve_minimum else min(floor, 0.0)


def _split_times(
    t: FloatArray, intervals: IntArray, pieces: IntArray
) -> tuple[FloatArray, IntArray]:
    """Times splitting each listed interval of ``t`` into ``pieces`` equal parts, and owners."""
    counts = pieces - 1
    owner = np.repeat(intervals, counts)
    offsets = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    step = (offsets + 1) / np.repeat(pieces, counts)
    return t[owner] + step * (t[owner + 1] - t[owner]), owner


def _result(
    bounded: bool,
    m: FloatArray,
    lower: FloatArray,
    t: FloatArray,
    seg: IntArray,
    segments: int,
    tol: float,
    complete: bool,
) -> MotionMargin:
    checked = float(m.min())
    per_segment = np.full(segments, np.inf)
    if lower.size:
        np.minimum.at(per_segment, seg[:-1], lower)
    if not (checked >= 0.0):  # a violation at a checked instant: report it as it is
        worst = int(np.argmin(m))
        np.minimum.at(per_segment, seg[~(m >= 0.0)], -np.inf if checked == -np.inf else checked)
        established, when = checked, float(t[worst])
    elif lower.size:
        k = int(np.argmin(lower))
        established, when = float(lower[k]), float(t[k])
    else:
        established, when = checked - (0.0 if bounded else tol), float(t[0])
    return MotionMargin(
        method="bound" if bounded else "refined_sampling",
        min_margin_px=established,
        checked_min_margin_px=checked,
        worst_time_s=when,
        instants=int(t.size),
        tolerance_px=tol,
        segment_min_px=per_segment,
        complete=complete,
        segment_steps=np.bincount(seg[:-1], minlength=segments)[:segments].astype(np.int64),
        segment_complete=np.ones(segments, dtype=bool),
    )
