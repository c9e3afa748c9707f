"""Rounds of single-joint moves: a search for controllers that move one joint at a time.

A ``joint_sequential`` controller moves the joints of a segment one after the other, in its
order. So a plan with ``m`` inserted waypoints is ``m + 1`` *rounds*, each a move of every
joint alone, in the order. A joint moved alone keeps the target in view only over a window
around its value (often a few degrees: the camera swings with it), and that window changes
with the other joints. Random states joined by joint-by-joint edges rarely see the target all
the way, which is why the informed candidates and RRT-Connect so often fail on these
controllers.

This search builds rounds that are visible by construction: from a state, each joint in the
order moves to a value inside its *window* (:func:`joint_window`: the grid values of that
joint, the others held, that are within the limits and see the target with the edge
checker's floor margin, contiguous with the current value), towards the goal or at random.
Rounds grow a tree forward from the start and, with the order reversed, backward from each
goal solution (a backward round from ``b`` gives a state ``a`` whose round to ``b`` is
visible). A forward state and a backward state are then joined by one more round, checked
with :meth:`~visway.planning.edges.EdgeChecker.quick`, fewest rounds first; the path is
accepted only through :meth:`~visway.planning.edges.EdgeChecker.proven_ok` (the windows are
checked on a grid, the proof covers every instant).
"""

from __future__ import annotations

import math

import numpy as np

from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.typing import FloatArray, IntArray

__all__ = ["joint_window", "rounds_search", "window_reference"]

#: Forward and backward pairs tried per number of rounds and goal, nearest first.
PAIRS_PER_LENGTH = 600

#: Grid steps of a joint's window checked in the first chunk each way (then 4x more).
WINDOW_CHUNK = 12

#: In two expansions of three, the probability that a joint moves towards the other tree's
#: root (as far as its window allows) rather than to a random value inside its window; the
#: third expansion moves every joint at random.
GREEDY = 0.7


def joint_window(edges: EdgeChecker, q: FloatArray, joint: int) -> tuple[float, float]:
    """The window [rad] of ``joint`` moved alone from ``q`` (n,): ``(low, high)``.

    One kernel call (``_kernels.joint_window``) for a checker without a scene, else
    :func:`window_reference`.
    """
    lim = edges.limits
    bounds = (float(lim.lower[joint]), float(lim.upper[joint]))
    out = edges.checker.joint_window(q, joint, edges.step_rad, bounds, edges.floor_px)
    return window_reference(edges, q, joint) if out is None else out


def window_reference(edges: EdgeChecker, q: FloatArray, joint: int) -> tuple[float, float]:
    """The window [rad] of ``joint`` moved alone from ``q`` (n,), through the checker.

    The values ``q[joint] +- k * edges.step_rad`` (k = 1, 2, ...) up to the first that
    leaves the limits or fails :meth:`~visway.planning.edges.EdgeChecker.states_ok` (``q``
    within the limits); the window ends at the last grid value before it (``q[joint]``
    itself when the first fails). The grid is checked outwards in growing chunks (most
    windows are a few degrees wide).
    """
    lim = edges.limits
    value = float(q[joint])
    step = edges.step_rad
    room = (
        max(math.floor((value - float(lim.lower[joint])) / step), 0),
        max(math.floor((float(lim.upper[joint]) - value) / step), 0),
    )
    reach = [0, 0]  # visible steps in a row, downwards and upwards
    open_side = [room[0] > 0, room[1] > 0]
    chunk = WINDOW_CHUNK
    while open_side[0] or open_side[1]:
        parts = []
        for side, sign in ((0, -1.0), (1, 1.0)):
            if open_side[side]:
                top = min(reach[side] + chunk, room[side])
                parts.append((side, np.arange(reach[side] + 1, top + 1) * (sign * step)))
        offsets = np.concatenate([p for _, p in parts])
        states = np.repeat(q[None, :], offsets.size, axis=0)
        states[:, joint] = value + offsets
        # the grid is inside the joint's limits and ``q`` in all of them: only the margin
        ok = edges.checker.margins(states) >= edges.floor_px
        start = 0
        for side, part in parts:
            seen = ok[start : start + part.size]
            start += part.size
            good = part.size if seen.all() else int(np.argmin(seen))
            reach[side] += good
            open_side[side] = good == part.size and reach[side] < room[side]
        chunk *= 4
    return value - reach[0] * step, value + reach[1] * step


def _round(
    edges: EdgeChecker,
    q: FloatArray,
    toward: FloatArray,
    order: IntArray,
    rng: np.random.Generator,
    greedy: float,
) -> FloatArray:
    """One round from ``q``: each joint of ``order`` to a value inside its window."""
    out = q.copy()
    for j in order.tolist():
        low, high = joint_window(edges, out, j)
        if rng.random() < greedy:
            out[j] = min(max(float(toward[j]), low), high)
        else:
            out[j] = rng.uniform(low, high)
    return out


def _grow(
    edges: EdgeChecker,
    root: FloatArray,
    toward: FloatArray,
    order: IntArray,
    rng: np.random.Generator,
    width: int,
    depth: int,
    deadline: float,
) -> list[list[tuple[FloatArray, tuple[FloatArray, ...]]]]:
    """Layers of a tree of rounds: layer ``k`` holds states ``k`` rounds from ``root``.

    Each entry is ``(state, path)``, ``path`` the states after each round from ``root``
    (excluded) to ``state`` (included).
    """
    layers: list[list[tuple[FloatArray, tuple[FloatArray, ...]]]] = [[(root, ())]]
    for _ in range(depth):
        previous = layers[-1]
        layer = []
        for i in range(width):
            if clock() > deadline:
                break
            state, path = previous[i % len(previous)]
            nxt = _round(edges, state, toward, order, rng, GREEDY if i % 3 else 0.0)
            layer.append((nxt, (*path, nxt)))
        if not layer:
            break
        layers.append(layer)
    return layers


def rounds_search(
    q0: FloatArray,
    goals: FloatArray,
    edges: EdgeChecker,
    deadline: float,
    seed: int,
    width: int = 40,
    depth: int = 3,
    most_inserted: int | None = None,
) -> tuple[FloatArray, int] | None:
    """A proven joint-by-joint motion from ``q0`` to one of ``goals``, fewest rounds first.

    Args:
        q0: (n,) start [rad].
        goals: (G, n) in-limit goal solutions [rad].
        edges: The task's edge checker; its interpolator must move one joint at a time
            (``edges.sequential_order`` not None).
        deadline: :func:`~visway.planning.budget.clock` value at which to stop.
        seed: Seed of the random moves (same seed, same result unless the deadline cuts in).
        width: States per layer of each tree.
        depth: Layers of each tree (rounds from its root); a path has at most
            ``2 * depth`` inserted waypoints.
        most_inserted: Look only for paths with at most this many inserted waypoints.

    Returns:
        ``(path, goal)``: the (K, n) waypoints from ``q0`` to ``goals[goal]`` whose motion is
        proven visible, or None when none was found before the deadline.
    """
    order = edges.sequential_order
    if order is None or goals.shape[0] == 0 or (most_inserted is not None and most_inserted < 0):
        return None
    rng = np.random.default_rng(seed)
    backward = order[::-1].copy()
    ranked = np.argsort(np.abs(goals - q0).sum(axis=1), kind="stable")
    best: tuple[FloatArray, int] | None = None
    for g in ranked.tolist():
        goal = goals[g]
        fewest = 2 * depth if most_inserted is None else min(2 * depth, most_inserted)
        if best is not None:
            fewest = min(fewest, best[0].shape[0] - 3)
        forward = _grow(edges, q0, goal, order, rng, width, depth, deadline)
        back = _grow(edges, goal, q0, backward, rng, width, depth, deadline)
        found = _join(q0, goal, forward, back, edges, fewest, deadline)
        if found is not None:
            best = (found, g)
        if clock() > deadline or (best is not None and best[0].shape[0] <= 3):
            break
    return best


def _join(
    q0: FloatArray,
    goal: FloatArray,
    forward: list[list[tuple[FloatArray, tuple[FloatArray, ...]]]],
    back: list[list[tuple[FloatArray, tuple[FloatArray, ...]]]],
    edges: EdgeChecker,
    most: int,
    deadline: float,
) -> FloatArray | None:
    """The path with the fewest rounds (at most ``most + 1``) joining the two trees.

    A joining round from ``a`` to ``b`` first moves the order's first joint alone from
    ``a`` to ``b``'s value, and last moves the order's last joint alone to ``b``; so only
    pairs with ``b``'s first value inside ``a``'s window and ``a``'s last value inside
    ``b``'s window (each widened by one grid step) are checked
    (:meth:`~visway.planning.edges.EdgeChecker.quick`), nearest first.
    """
    order = edges.sequential_order
    assert order is not None
    first, last = int(order[0]), int(order[-1])
    windows: dict[tuple[int, int], FloatArray] = {}

    def layer_windows(tree: int, k: int) -> FloatArray:
        if (tree, k) not in windows:
            layer, joint = (forward[k], first) if tree == 0 else (back[k], last)
            windows[(tree, k)] = np.array([joint_window(edges, q, joint) for q, _ in layer])
        return windows[(tree, k)]

    for total in range(most + 1):
        for k in range(min(total, len(forward) - 1) + 1):
            rest = total - k
            if rest > len(back) - 1:
                continue
            a_states = np.array([q for q, _ in forward[k]])
            b_states = np.array([q for q, _ in back[rest]])
            slack = np.array([-edges.step_rad, edges.step_rad])  # quick samples off the grid
            wa, wb = layer_windows(0, k) + slack, layer_windows(1, rest) + slack
            bf = b_states[None, :, first]
            al = a_states[:, None, last]
            fits = (bf >= wa[:, None, 0]) & (bf <= wa[:, None, 1])
            fits &= (al >= wb[None, :, 0]) & (al <= wb[None, :, 1])
            ia, ib = np.nonzero(fits)
            if ia.size == 0:
                continue
            gap = np.abs(a_states[ia] - b_states[ib]).sum(axis=1)
            for p in np.argsort(gap, kind="stable")[:PAIRS_PER_LENGTH].tolist():
                if clock() > deadline:
                    return None
                (a, a_path), (b, b_path) = forward[k][ia[p]], back[rest][ib[p]]
                if not edges.quick(a, b):
                    continue
                path = _distinct(np.array([q0, *a_path, *reversed(b_path), goal]))
                if edges.proven_ok(path):
                    return path
    return None


def _distinct(path: FloatArray) -> FloatArray:
    """``path`` (K, n) without a state equal to the one before it."""
    keep = np.ones(path.shape[0], dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    out: FloatArray = path[keep]
    return out
