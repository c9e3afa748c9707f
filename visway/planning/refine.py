"""Fewer waypoints by optimisation: move the waypoints, not only choose among the path's states.

:mod:`visway.planning.shortcut` keeps a subsequence of a path's own states. A joint-by-joint
controller (``joint_sequential``) strays far from the smooth path an IBVS strategy found, so
the subsequences that stay visible are short and a plan needs many of them; yet plans with
far fewer waypoints often exist elsewhere. This module looks for them directly: for ``m = 1,
2, ...`` inserted waypoints (at most ``max_inserted``) it starts from the states at ``m``
evenly spaced fractions of each given path's length (and a few seeded perturbations) and
minimises a smooth penalty of the controller's geometric path with SciPy's L-BFGS-B inside
the joint limits (:meth:`visway.vision.visibility.VisibilityChecker.path_penalty`: a C1
hinge on every vertex's distance below ``floor + 3 px`` and on its depth, at a fixed number of
samples per leg, with its analytic gradient from the camera Jacobian), until the penalty is
zero. The result is accepted only through the same proof as every other plan
(:meth:`EdgeChecker.proven_ok`); when the proof rejects it, the samples are doubled and the
descent resumed.

The penalty models the straight joint-space line (``joint_linear``, ``lspb``, ``quintic``,
and ``hermite`` as a proxy, which the proof then settles) and the joint-by-joint polyline;
the Cartesian interpolation is not optimised here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import ThreadpoolController

from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.typing import FloatArray, IntArray

__all__ = ["eliminate_waypoints", "optimise_waypoints"]

#: Samples per leg of the penalty (doubled while the proof rejects a zero-penalty answer).
_PER_LEG = 12
#: Inserted waypoints on either side of a removed one that move first to absorb it.
_WINDOW = 4
#: Margin above the edge checker's floor the penalty asks of every sample [px].
_WANT_EXTRA_PX = 3.0

#: Interpolations whose geometric path the penalty models.
_MODELLED = frozenset({"joint_linear", "lspb", "quintic", "hermite", "joint_sequential"})


class _ClearedError(Exception):
    """Raised inside the objective once a candidate has no penalty left."""

    def __init__(self, x: FloatArray) -> None:
        super().__init__()
        self.x = x


class _Problem:
    """The path penalty of ``m`` inserted waypoints as a function of their flattened joints."""

    def __init__(
        self,
        q0: FloatArray,
        goal: FloatArray,
        m: int,
        edges: EdgeChecker,
        order: IntArray,
        deadline: float,
    ) -> None:
        self.q0, self.goal, self.m = q0, goal, m
        self.edges, self.order, self.deadline = edges, order, deadline
        self.per_leg = _PER_LEG
        lower, upper = np.tile(edges.limits.lower, m), np.tile(edges.limits.upper, m)
        self.bounds = list(zip(lower, upper, strict=True))

    def waypoints(self, x: FloatArray) -> FloatArray:
        """(m + 2, n) start, the inserted waypoints (clipped into the limits), goal."""
        lower, upper = self.edges.limits.lower, self.edges.limits.upper
        inner = np.clip(x.reshape(self.m, self.q0.shape[0]), lower, upper)
        return np.vstack([self.q0, inner, self.goal])

    def objective(self, x: FloatArray) -> tuple[float, FloatArray]:
        """The penalty and its gradient; ``_ClearedError`` at zero, TimeoutError at the deadline."""
        if clock() > self.deadline:
            raise TimeoutError
        value, grad = self.edges.checker.path_penalty(
            self.waypoints(x), self.order, self.per_leg, self.edges.floor_px + _WANT_EXTRA_PX
        )
        if value <= 0.0:
            raise _ClearedError(x)
        return value, grad[1:-1].ravel()


def _initial(path: FloatArray, m: int) -> FloatArray:
    """(m, n) states at ``m`` evenly spaced fractions of the polyline ``path``'s length."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    total = float(steps.sum())
    if total <= 0.0:
        return np.repeat(path[:1], m, axis=0)
    s = np.concatenate([[0.0], np.cumsum(steps)]) / total
    fractions = np.linspace(0.0, 1.0, m + 2)[1:-1]
    return np.stack([np.interp(fractions, s, path[:, j]) for j in range(path.shape[1])], axis=1)


_TIMEOUT = np.empty(0)


_CONTROLLER: list[ThreadpoolController] = []


def _blas() -> ThreadpoolController:
    """The process's thread pools (libraries loaded so far), found at the first call."""
    if not _CONTROLLER:
        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0]


def _descend(problem: _Problem, x0: FloatArray, evaluations: int) -> FloatArray | None:
    """L-BFGS-B from ``x0`` until the penalty is zero: the point, None, or ``_TIMEOUT``.

    BLAS is held to one thread: L-BFGS-B's many tiny BLAS calls otherwise wait on idle
    threads whenever the cores are busy (measured 10x slower on a loaded 2-core machine).
    The thread pools are found once per process (:func:`_blas`): finding them costs ~3 ms.
    """
    try:
        with _blas().limit(limits=1, user_api="blas"):
            minimize(
                problem.objective,
                x0,
                jac=True,
                method="L-BFGS-B",
                bounds=problem.bounds,
                options={"maxfun": evaluations, "maxiter": evaluations},
            )
    except TimeoutError:
        return _TIMEOUT
    except _ClearedError as cleared:
        return np.asarray(cleared.x, dtype=np.float64)
    return None


def optimise_waypoints(
    paths: Sequence[FloatArray],
    edges: EdgeChecker,
    deadline: float,
    fewer_than: int,
    seed: int = 0,
    max_inserted: int = 5,
    restarts: int = 2,
    evaluations: int = 150,
) -> FloatArray | None:
    """The fewest inserted waypoints (below ``fewer_than``) found by moving them, or None.

    Args:
        paths: Visible paths (K, n) [rad] with the same start and goal (e.g. the IBVS path
            and the plan's waypoints); their states seed the search, the first's start and
            goal are kept exactly.
        edges: The task's edge checker.
        deadline: :func:`~visway.planning.budget.clock` value at which to stop.
        fewer_than: Only plans with fewer inserted waypoints than this are looked for.
        seed: Seed of the restarts' perturbations.
        max_inserted: Most inserted waypoints tried.
        restarts: Optimiser runs per waypoint count from perturbed states, after one run
            from the evenly spaced states of each path.
        evaluations: Penalty evaluations per optimiser run.

    Returns:
        (m + 2, n) waypoints whose motion was proven visible, or None.
    """
    if edges.interpolator.name not in _MODELLED:
        return None
    seeds = [np.asarray(p, dtype=np.float64) for p in paths]
    q0, goal = seeds[0][0], seeds[0][-1]
    order = edges.sequential_order
    order_arr = np.empty(0, dtype=np.int64) if order is None else order
    rng = np.random.default_rng(seed)
    for m in range(1, min(max_inserted, fewer_than - 1) + 1):
        problem = _Problem(q0, goal, m, edges, order_arr, deadline)
        bases = [_initial(p, m) for p in seeds]
        starts = bases + [
            bases[0] + rng.normal(0.0, 0.15 * (k + 1), bases[0].shape) for k in range(restarts)
        ]
        for x0 in starts:
            found = _descend(problem, x0.ravel(), evaluations)
            if found is None:
                continue
            if found is _TIMEOUT:
                return None
            proven = _proven(problem, found, evaluations)
            if proven is not None:
                return proven
    return None


def _proven(problem: _Problem, found: FloatArray, evaluations: int) -> FloatArray | None:
    """The waypoints of a zero-penalty point once the proof accepts them, or None.

    The proof examines every instant; while it rejects, the penalty's samples are doubled
    and the descent resumed (at most three times).
    """
    for _refine in range(3):
        wp = problem.waypoints(found)
        if problem.edges.proven_ok(wp):
            problem.per_leg = _PER_LEG
            return wp
        problem.per_leg *= 2
        again = _descend(problem, found, evaluations)
        if again is None or again is _TIMEOUT:
            break
        found = again
    problem.per_leg = _PER_LEG
    return None


def _removals(scores: list[tuple[float, int]], inserted: int) -> list[list[int]]:
    """Which inserted waypoints to try removing: about half at once, then one at a time.

    ``scores`` are ``(penalty without it, index)`` sorted best first; the batch takes the
    best non-neighbouring ones.
    """
    trials: list[list[int]] = []
    if inserted >= 6:
        batch: list[int] = []
        for _score, i in scores:
            if all(abs(i - j) > 1 for j in batch):
                batch.append(i)
            if len(batch) >= inserted // 2:
                break
        trials.append(batch)
    return trials + [[i] for _score, i in scores]


def _scores(
    wp: FloatArray, edges: EdgeChecker, order: IntArray, want: float
) -> list[tuple[float, int]]:
    """Every inserted waypoint's removal score, best (lowest) first: ``(score, index)``.

    The penalty is a sum over the legs' samples (divided by their count, the same for every
    plan of ``M - 1`` waypoints), so the plan without waypoint ``i`` differs from every other
    such plan only by its merged leg ``i - 1 -> i + 1`` against the two legs it replaces: the
    score is that difference, which orders the removals as the whole plan's penalty would,
    from two one-leg evaluations per waypoint instead of one of the whole plan.
    """
    legs = [
        float(edges.checker.path_penalty(wp[h : h + 2], order, _PER_LEG, want)[0])
        for h in range(wp.shape[0] - 1)
    ]
    merged = [
        float(edges.checker.path_penalty(wp[[i - 1, i + 1]], order, _PER_LEG, want)[0])
        for i in range(1, wp.shape[0] - 1)
    ]
    return sorted((merged[i - 1] - legs[i - 1] - legs[i], i) for i in range(1, wp.shape[0] - 1))


def _absorbed(
    waypoints: FloatArray, edges: EdgeChecker, order: IntArray, deadline: float, evaluations: int
) -> FloatArray | None:
    """``waypoints`` with their inserted ones moved (ends fixed) until proven, or None.

    The descent from where they are, then the proof (:func:`_proven`); ``_TIMEOUT`` at the
    deadline.
    """
    problem = _Problem(waypoints[0], waypoints[-1], waypoints.shape[0] - 2, edges, order, deadline)
    found = _descend(problem, waypoints[1:-1].ravel(), evaluations)
    if found is None or found is _TIMEOUT:
        return found
    return _proven(problem, found, evaluations)


def _local(
    trial: FloatArray,
    gap: int,
    edges: EdgeChecker,
    order: IntArray,
    deadline: float,
    evaluations: int,
) -> FloatArray | None:
    """``trial`` with the waypoints around ``gap`` moved to absorb a removal, or None.

    ``trial`` lost the waypoint between rows ``gap - 1`` and ``gap``; the (at most)
    ``_WINDOW`` inserted waypoints on either side of that gap descend with the rest fixed (a
    small problem: their legs only), and the answer is kept when the proof accepts the whole
    motion (a segment of these interpolations depends only on its two waypoints, except
    ``hermite``'s tangents, which the whole motion's proof settles). ``_TIMEOUT`` at the
    deadline.
    """
    lo = max(1, gap - _WINDOW)
    hi = min(trial.shape[0] - 2, gap + _WINDOW - 1)
    if hi < lo or hi - lo + 1 >= trial.shape[0] - 2:
        return None  # the window is the whole plan: the global descent does it
    proven = _absorbed(trial[lo - 1 : hi + 2], edges, order, deadline, evaluations)
    if proven is None or proven is _TIMEOUT:
        return proven
    out = trial.copy()
    out[lo : hi + 1] = proven[1:-1]
    return out if edges.proven_ok(out) else None


def eliminate_waypoints(
    waypoints: FloatArray, edges: EdgeChecker, deadline: float, evaluations: int = 300
) -> FloatArray | None:
    """Fewer waypoints by continuation: remove some, move the others to absorb them, repeat.

    From a visible plan, every inserted waypoint is scored by the penalty of the plan
    without it (:func:`_scores`: the merged leg against the two it replaces); about half of
    them (the best, not neighbours) are removed at once, else the best single one, and the
    remaining inserted waypoints descend (L-BFGS-B, as :func:`optimise_waypoints`) from
    where they are until the penalty is zero and the proof accepts the motion. A single
    removal is first absorbed by its (at most) ``_WINDOW`` neighbours on either side alone
    when those are not every inserted waypoint (:func:`_local`: a problem of their legs
    only), and by every inserted waypoint when they cannot. Starting next to a solution,
    this reaches counts that a descent from evenly spaced states does not
    (``joint_sequential`` plans of 20 or more inserted waypoints come down to 4-6). Stops
    when no removal works or at ``deadline``.

    Args:
        waypoints: (M, n) waypoints [rad] of a visible plan, start and goal included.
        edges: The task's edge checker.
        deadline: :func:`~visway.planning.budget.clock` value at which to stop.
        evaluations: Penalty evaluations per descent.

    Returns:
        (M', n) waypoints, M' < M, whose motion was proven visible, or None.
    """
    if edges.interpolator.name not in _MODELLED:
        return None
    order = edges.sequential_order
    order_arr = np.empty(0, dtype=np.int64) if order is None else order
    want = edges.floor_px + _WANT_EXTRA_PX
    wp = np.asarray(waypoints, dtype=np.float64)
    best = None
    while wp.shape[0] > 2 and clock() < deadline:
        scores = _scores(wp, edges, order_arr, want)
        for removed in _removals(scores, wp.shape[0] - 2):
            trial = np.delete(wp, removed, axis=0)
            if trial.shape[0] == 2:
                if edges.proven_ok(trial):
                    return trial
                continue
            if len(removed) == 1:  # first the neighbours alone, then every waypoint
                near = _local(trial, removed[0], edges, order_arr, deadline, evaluations)
                if near is _TIMEOUT:
                    return best
                if near is not None:
                    wp = best = near
                    break
            proven = _absorbed(trial, edges, order_arr, deadline, evaluations)
            if proven is _TIMEOUT:
                return best
            if proven is not None:
                wp = best = proven
                break
        else:
            return best
    return best
