"""The every-instant margin of a joint-space motion, advanced on the path parameter.

For ``joint_linear``, ``lspb`` and ``quintic`` every segment is the straight joint-space line
``q0 + f (q1 - q0)`` run by a monotone time law ``f = s(t)``; for ``joint_sequential`` it is
a staircase, one joint after the other at constant speed. Along either path every joint
moves monotonically between any two points, so the bound of
:mod:`visway.vision.margin_bound` between two points of the path holds whatever the time law,
and the conservative advancement of :func:`visway.planning.motion_check.motion_margin` runs on
the path parameter instead of time: the line's fraction ``f`` in ``[0, 1]``, or the
staircase's own clock (each joint's window of
:class:`~visway.trajectory.joint_sequential.SequentialSegmentPlan`). The checked points
start at the waypoints: no frame-rate samples are needed for the proof, since every instant
of the motion is a point of the path and every point of the path is passed at an instant.

Each segment is walked from its start: from a checked point the path advances as far as
the bound from that point stays at or above the floor (the step is found by doubling or
halving and four bisections, so it is within 6.25 % of the longest such step), and the
point there is checked. On a straight line of a revolute chain the bound is the first-order
one or else the Taylor one, second and third order
(:class:`~visway.vision.taylor_bound.TaylorBound`).
The floor is the smallest checked margin less the tolerance, and at most zero: this first
pass is the yes/no certificate (``resolve_minimum=False``). To resolve the minimum, every
interval whose bound then lies below the smallest checked margin less the tolerance is
walked again with that floor (an interval keeps its first bound if the second walk's is
lower: both are proofs); in the first pass, a valley probe well inside its step (the point
checked where the series puts the smallest margin) splits the step's interval there, so the
second pass can prove each side of the valley from its ends. A checked margin below zero
ends the walks. On a
:class:`~visway.vision.visibility.VisibilityChecker` without a scene the whole advancement
is one call of ``_kernels.advance_margin``; :func:`reference_advance` is its plain twin, the
same walks on any :class:`~visway.planning.motion_types.MarginBounds` (``visway check``
runs it on :class:`~visway.vision.margin_bound.ReferenceBounds`, so it checks the
planner's points).

What the result means is what ``motion_margin`` reports, with two differences of wording:
``instants`` counts the checked points of the path (each passed at one instant of the
motion, not frames), and ``checked_min_margin_px`` is the smallest margin at those points.
``worst_time_s`` is the instant at which the motion passes the point with the smallest
checked margin (resolved, the established minimum lies within the tolerance of that margin;
for a line, the plan's inverse time law).
"""

from __future__ import annotations

import numpy as np

from visway._kernels import PATH_SHORTEST, PROBE_SPLIT
from visway.kinematics.limits import JointLimits
from visway.planning.motion_types import MarginBounds, MotionCheckOptions, MotionMargin
from visway.planning.path_walk import Walk
from visway.trajectory import Interpolator
from visway.trajectory.base import PiecewiseInterpolator
from visway.trajectory.joint_linear import LinearSegmentPlan
from visway.trajectory.joint_sequential import SequentialSegmentPlan
from visway.trajectory.lspb import LSPBSegmentPlan
from visway.trajectory.quintic import QuinticSegmentPlan
from visway.typing import BoolArray, FloatArray, IntArray
from visway.vision.taylor_bound import TaylorBound
from visway.vision.visibility import PathAdvance, VisibilityChecker

__all__ = ["PATH_INTERPOLATIONS", "path_margin", "reference_advance"]

#: Interpolations whose joints move monotonically along a path known from the waypoints.
PATH_INTERPOLATIONS = frozenset({"joint_linear", "lspb", "quintic", "joint_sequential"})
#: The plans of straight segments, each with ``time_at`` (the inverse of its time law).
LINE_PLANS = (LinearSegmentPlan, LSPBSegmentPlan, QuinticSegmentPlan)


def path_margin(
    bounds: MarginBounds,
    interpolator: Interpolator,
    waypoints: FloatArray,
    limits: JointLimits,
    options: MotionCheckOptions,
) -> MotionMargin | None:
    """The margin at every instant of a joint-space motion, advanced on the path.

    Args:
        bounds: The margin bound: a
            :class:`~visway.vision.visibility.VisibilityChecker` without a scene runs the
            kernel, any other bound :func:`reference_advance`.
        interpolator: The controller's interpolation.
        waypoints: (M, n) joints [rad].
        limits: Joint limits (the interpolator's timing).
        options: Tolerance and limits.

    Returns:
        The established margin, or None when this path does not apply (another
        interpolation, or ``options.advancement`` is ``"instants"``).

    Raises:
        ShapeError, InvalidInputError, InterpolationError: As the interpolator's sampling.
    """
    if not (
        options.advancement == "path"
        and interpolator.name in PATH_INTERPOLATIONS
        and isinstance(interpolator, PiecewiseInterpolator)
    ):
        return None
    wp, plan, durations = interpolator.checked_plan(waypoints, limits)
    sequential = isinstance(plan, SequentialSegmentPlan)
    if not sequential and not isinstance(plan, LINE_PLANS):
        return None
    if isinstance(plan, SequentialSegmentPlan):
        start, end, spans = plan.move_start, plan.move_end, durations
    else:  # straight lines: no rows (the kernel's convention)
        n = wp.shape[1]
        start = end = _NO_ROWS[n] if n in _NO_ROWS else np.zeros((0, n))
        spans = _NO_SPANS
    refine = (options.tolerance_px, options.resolve_minimum, options.max_instants)
    out = None
    if isinstance(bounds, VisibilityChecker):
        out = bounds.advance_margin(wp, start, end, spans, refine)
    if out is None:
        second = None
        if not sequential:
            second = TaylorBound.of(bounds.robot, bounds.camera, bounds.points_in_base)
        out = reference_advance(bounds, wp, start, end, spans, refine, second)
    seg, local = out.worst_segment, out.worst_parameter
    spent = durations.tolist()
    if isinstance(plan, LINE_PLANS):
        local = _line_time(plan, seg, local, spent[seg])
    begin = 0.0
    for d in spent[:seg]:  # sequentially, as the sampling adds
        begin = begin + d
    return MotionMargin(  # by position: the fields of MotionMargin in order (a per-motion cost)
        "bound",
        out.min_margin_px,
        out.checked_min_margin_px,
        begin + local,
        out.points,
        options.tolerance_px,
        out.segment_min_px,
        out.complete,
        out.segment_steps,
        out.segment_complete,
    )


#: The kernel's "straight lines" arguments, made once: no rows (zero-size, so nothing can
#: change them; writable, so the kernel's compiled signature stays the one of fresh arrays).
_NO_SPANS = np.zeros(0)
_NO_ROWS: dict[int, FloatArray] = {n: np.zeros((0, n)) for n in range(1, 13)}


def _line_time(
    plan: LinearSegmentPlan | LSPBSegmentPlan | QuinticSegmentPlan,
    segment: int,
    fraction: float,
    duration: float,
) -> float:
    """The local time [s] at which a straight segment reaches ``fraction`` of its line."""
    if fraction <= 0.0 or duration <= 0.0:
        return 0.0
    if fraction >= 1.0:
        return duration
    return min(max(float(plan.time_at(segment, fraction)), 0.0), duration)


def reference_advance(
    bounds: MarginBounds,
    waypoints: FloatArray,
    move_start: FloatArray,
    move_end: FloatArray,
    spans: FloatArray,
    refine: tuple[float, bool, int],
    second: TaylorBound | None = None,
) -> PathAdvance:
    """The plain twin of ``_kernels.advance_margin``: the same walks, on any bound.

    Arguments as :meth:`visway.vision.visibility.VisibilityChecker.advance_margin`;
    ``second``, the Taylor bound of straight lines (the kernel's for a revolute
    chain: its frames and distances; the step is the series bound's), is not used on a
    staircase.
    """
    tol, resolve, most = refine
    wp = np.asarray(waypoints, dtype=np.float64)
    S = wp.shape[0] - 1
    if spans.shape[0] == 0:  # straight lines
        move_start, move_end = np.zeros((S, wp.shape[1])), np.ones((S, wp.shape[1]))
        spans = np.any(wp[1:] != wp[:-1], axis=1).astype(np.float64)
    else:
        second = None
    walk = Walk(bounds, wp, move_start, move_end, spans, second)
    done = np.ones(S, dtype=bool)
    complete = True
    jobs = [[j, j + 1, j, 0.0, float(spans[j])] for j in range(S) if spans[j] > 0.0]
    rows: list[list[float]] = []
    for phase in range(2):
        rows = []
        for job in jobs:
            if phase == 1 and not (job[5] < walk.checked - tol and job[4] - job[3] > PATH_SHORTEST):
                rows.append(job)
                continue
            a, end, seg = int(job[0]), int(job[1]), int(job[2])
            xa, xe = job[3], job[4]
            if (
                phase == 1
                and walk.series is not None
                and walk.joins(a, end, seg, walk.checked - tol, xe - xa)
            ):  # proven from both ends without a new point
                rows.append([*job[:5], walk.checked - tol, job[6]])
                continue
            step = xe - xa
            first = len(rows)
            while True:
                b, xb, proven, probe, xp = end, xe, -np.inf, -1, 0.0
                floor = walk.floor(phase, tol)
                if not (walk.checked >= 0.0):
                    pass  # a checked point already loses the target: the rest is one interval
                elif len(walk.geo) >= most:
                    complete = False
                    done[seg] = False
                else:
                    xb, ok, series = walk.advance(a, seg, xa, xe, step, floor)
                    proven = floor if ok else -np.inf
                    step = xb - xa
                    if series and resolve and len(walk.geo) < most:
                        # a probe at the series' smallest margin (the kernel's)
                        hv, mv = walk.valley(a, seg, min(2.0 * step, xe - xa))
                        if hv > 0.0 and mv < walk.checked - tol:
                            probe, xp = walk.add(seg, xa + hv), xa + hv
                    if b == end and xb < xe:
                        b = walk.add(seg, xb)
                    elif b == end:
                        xb = xe
                if phase == 0 and probe >= 0 and _splits(xa, xp, xb):  # the probe splits it
                    rows.append(walk.interval(a, probe, seg, xa, xp, proven))
                    a, xa = probe, xp
                rows.append(walk.interval(a, b, seg, xa, xb, proven))
                if b == end:
                    break
                a, xa = b, xb
            if phase == 1 and not (min(r[5] for r in rows[first:]) >= job[5]):
                rows[first:] = [job]  # both bound the interval: a second walk never lowers it
        jobs = rows
        if not resolve or not (walk.checked >= 0.0):
            break
    iv = np.array(rows, dtype=np.float64).reshape(-1, 7)
    return _summary(
        np.array([g[0] for g in walk.geo]),
        np.array(walk.x),
        np.array(walk.owner, dtype=np.int64),
        iv[:, 2].astype(np.int64),
        iv[:, 5],
        done,
        complete,
        S,
    )


def _splits(xa: float, xp: float, xb: float) -> bool:
    """The valley probe at ``xp`` splits the step ``[xa, xb]`` (``_kernels._splits``)."""
    edge = PROBE_SPLIT * (xb - xa)
    return xp - xa >= edge and xb - xp >= edge


def _summary(
    m: FloatArray,
    x: FloatArray,
    owner: IntArray,
    seg: IntArray,
    low: FloatArray,
    done: BoolArray,
    complete: bool,
    segments: int,
) -> PathAdvance:
    """The result of the twin's rounds, as the kernel sums them up."""
    checked = float(m.min())
    per_segment = np.full(segments, np.inf)
    np.minimum.at(per_segment, seg, low)
    steps = np.bincount(seg, minlength=segments).astype(np.int64)
    worst = int(np.argmin(m))  # where: the point with the smallest checked margin
    where = (int(owner[worst]), float(x[worst]))
    if not (checked >= 0.0):
        value = -np.inf if checked == -np.inf else checked
        np.minimum.at(per_segment, owner[~(m >= 0.0)], value)
        established = checked
    elif low.size:
        established = float(low[int(np.argmin(low))])
    else:
        established = checked
    return PathAdvance(
        segment_min_px=per_segment,
        segment_steps=steps,
        segment_complete=np.asarray(done, dtype=bool),
        checked_min_margin_px=checked,
        min_margin_px=established,
        worst_segment=where[0],
        worst_parameter=where[1],
        points=int(m.size),
        complete=complete,
    )
