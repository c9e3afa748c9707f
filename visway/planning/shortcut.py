"""Fewest waypoints: shorten a visible path to the fewest states the controller can connect.

For a path of states ``p_0 .. p_K`` (an IBVS path, a search tree's path, or the waypoints
of a plan), keep the fewest of them such that the controller's motion between consecutive
kept states keeps the target in view (each hop checked with
:meth:`visway.planning.edges.EdgeChecker.quick`, then proven), then among the hop-optimal
choices found the one with the shortest joint distance. Greedy farthest-reachable hops are
taken from the start forwards and from the goal backwards; the shorter of the two wins.
The whole shortened motion is proven once more at the end (``hermite``'s segments depend on
their neighbours); when it fails, the input is returned unchanged.
"""

from __future__ import annotations

import numpy as np

from visway.planning.edges import EdgeChecker
from visway.typing import FloatArray

__all__ = ["fewest_waypoints"]


def _candidates(path: FloatArray, keep: list[int], limit: int) -> list[int]:
    last = path.shape[0] - 1
    if last + 1 <= limit:
        return list(range(last + 1))
    grid = np.unique(np.round(np.linspace(0, last, limit)).astype(int)).tolist()
    return sorted(set(grid) | set(keep) | {0, last})


def _hops(path: FloatArray, idx: list[int], edges: EdgeChecker, forward: bool) -> list[int] | None:
    order = idx if forward else idx[::-1]
    chosen = [order[0]]
    pos = 0
    while order[pos] != order[-1]:
        for nxt in range(len(order) - 1, pos, -1):
            a, b = order[pos], order[nxt]
            qa, qb = (path[a], path[b]) if forward else (path[b], path[a])
            if edges.quick(qa, qb) and edges.proven_ok(np.stack([qa, qb])):
                chosen.append(b)
                pos = nxt
                break
        else:
            return None
    return chosen if forward else chosen[::-1]


def _distance(path: FloatArray, idx: list[int]) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path[idx], axis=0), axis=1)))


def fewest_waypoints(
    path: FloatArray,
    edges: EdgeChecker,
    *,
    keep: list[int] | None = None,
    max_candidates: int = 48,
) -> FloatArray:
    """The fewest states of ``path`` (K, n) whose controller motion keeps the target in view.

    Args:
        path: (K, n) joint states [rad], start first, goal last.
        edges: The task's edge checker.
        keep: Indices that must stay candidates (e.g. the current waypoints on an IBVS
            path), so the result is never worse than them.
        max_candidates: Most path states considered (evenly spaced, plus ``keep``).

    Returns:
        (M, n) waypoints [rad], start and goal included; ``path[keep]`` (or ``path``) when no
        shorter visible subsequence is found.
    """
    path = np.asarray(path, dtype=np.float64)
    fallback = path[sorted(set(keep))] if keep else path
    if path.shape[0] <= 2:
        return path
    idx = _candidates(path, keep or [], max_candidates)
    options = [
        h for h in (_hops(path, idx, edges, True), _hops(path, idx, edges, False)) if h is not None
    ]
    options.sort(key=lambda h: (len(h), _distance(path, h)))
    for hops in options:
        if len(hops) >= fallback.shape[0] and _distance(path, hops) >= _distance(
            fallback, list(range(fallback.shape[0]))
        ):
            break
        waypoints = path[hops]
        if edges.proven_ok(waypoints):
            return waypoints
    return fallback
