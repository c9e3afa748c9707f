"""How far the base can turn in one round of a joint-by-joint motion: a bound on its waypoints.

A ``joint_sequential`` controller with the default order moves the base first in every
segment, with the other joints still at the segment's start. So in round ``r`` (the
segment from waypoint ``r - 1`` to waypoint ``r``) the base turns through at most the
*sweep* of waypoint ``r - 1``: the largest turn of the base alone from that configuration
that keeps every vertex in the image minus the border (margin ``>= 0``) and the base in its
limits, in the direction of the turn. A plan with ``m`` inserted waypoints has ``m + 1``
rounds; the first turns at most the start's sweep and each of the others at most the largest
sweep of any configuration, so ``m >= ceil((|turn needed| - start sweep) / largest sweep)``
(the least over the in-limit goal solutions).

The largest sweep is not known exactly; this script takes the largest it sees over the
visible configurations of ``--views`` random camera views of the object (any direction and
roll, at 0.7-2x the start's distance; every in-limit IK branch) and over every waypoint of
the task's own plan. Sweeps are measured on a 0.5 deg grid and rounded up to the next grid
point (so the discretisation can only lower the bound). The bound is therefore an estimate:
a larger sweep somewhere unseen would lower it. Each plan must respect it (a plan with fewer
inserted waypoints than its bound would show the argument wrong); the script checks that.

Reads the ``--records`` file of ``scripts/random_tasks.py`` (the same ``--seed``) and
examines its ``joint_sequential`` tasks that were planned with waypoints. Run:
``python scripts/random_tasks.py --count 10000 --only joint_sequential --larger-count 0
--records RECORDS`` then ``python scripts/base_sweeps.py RECORDS``.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
from pathlib import Path

import numpy as np
from random_tasks import INTERPOLATIONS, ROBOT  # the same task stream (scripts/ on the path)

from visway.errors import NoVisiblePlanError, VisWayError
from visway.geometry import inverse
from visway.kinematics.limits import JointLimits
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.testing import random_task
from visway.typing import FloatArray
from visway.vision.visibility import VisibilityChecker

STEP_DEG = 0.5
TURNS = np.radians(np.arange(0.0, 180.0 + STEP_DEG, STEP_DEG))


def sweeps(
    checker: VisibilityChecker, q: FloatArray, lower: FloatArray, upper: FloatArray
) -> FloatArray:
    """Each joint's sweep [deg] from ``q`` (n,), alone, towards + and -, shape (n, 2).

    The sweep of joint ``j`` towards ``sign`` is the largest turn of ``j`` alone (the other
    joints at ``q``) over which every grid point keeps the margin ``>= 0`` and ``j`` in its
    limits, rounded up to the next grid point (so the discretisation can only lower a bound).
    """
    n = q.shape[0]
    K = TURNS.size
    Q = np.repeat(q[None], 2 * n * K, axis=0).reshape(n, 2, K, n)
    for j in range(n):
        Q[j, 0, :, j] = q[j] + TURNS
        Q[j, 1, :, j] = q[j] - TURNS
    flat = Q.reshape(-1, n)
    joint = np.repeat(np.arange(n), 2 * K)
    value = flat[np.arange(flat.shape[0]), joint]
    ok = (value >= lower[joint]) & (value <= upper[joint])
    ok[ok] = checker.margins(flat[ok]) >= 0.0
    ok = ok.reshape(n, 2, K)
    good = np.where(ok.all(axis=2), K - 1, np.argmin(ok, axis=2) - 1)  # last visible point
    return np.where(good >= 0, (good + 1) * STEP_DEG, 0.0)


def largest_sweeps(task: Task, views: int, rng: np.random.Generator) -> FloatArray:
    """The largest sweeps [deg] (n, 2) over the visible configurations of random views."""
    checker, lim = task.checker(), task.robot.limits
    centre = checker.points_in_base.mean(axis=0)
    start = task.robot.camera_pose(task.q_initial)[:3, 3]
    d0 = float(np.linalg.norm(start - centre))
    flange_of_camera = inverse(task.robot.camera_in_flange)
    best = np.zeros((task.q_initial.shape[0], 2))
    for _ in range(views):
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        x = np.cross(z, rng.normal(size=3))
        x /= np.linalg.norm(x)
        camera = np.eye(4)
        camera[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
        camera[:3, 3] = centre - d0 * rng.uniform(0.7, 2.0) * z
        try:
            solutions = task.robot.ik_solutions(camera @ flange_of_camera)
        except VisWayError:
            continue
        for q in solutions:
            if lim.within(q[None]) and checker.margins(q[None])[0] >= 0.0:
                best = np.maximum(best, sweeps(checker, q, lim.lower, lim.upper))
    return best


def plan_sweeps(checker: VisibilityChecker, waypoints: FloatArray, lim: JointLimits) -> FloatArray:
    """The largest sweeps [deg] (n, 2) at the configurations a plan's joints move from.

    In segment ``r`` joint ``j`` moves alone from ``(w_r[:j], w_(r-1)[j:])`` (the default
    order): every such configuration of the plan, so the plan's own moves are inside the
    largest sweep by construction.
    """
    n = waypoints.shape[1]
    best = np.zeros((n, 2))
    for r in range(1, waypoints.shape[0]):
        for j in range(n):
            c = np.concatenate([waypoints[r, :j], waypoints[r - 1, j:]])
            best[j] = np.maximum(best[j], sweeps(checker, c, lim.lower, lim.upper)[j])
    return best


def rounds_needed(turn: float, largest: float, first: float | None) -> int:
    """Fewest inserted waypoints for a joint to turn ``turn`` [deg] (one sign).

    Args:
        turn: The joint's net turn [deg] (> 0: towards +).
        largest: Its largest sweep in that direction [deg].
        first: Its sweep in that direction from the start, if it moves from the start in
            the first round (the first joint of the order); otherwise None (any round may
            turn it by ``largest``).
    """
    rest = abs(turn) - (first if first is not None else largest)
    if rest <= 0.0:
        return 0
    if largest <= 0.0:
        return 99
    # the first round turns at most ``first`` (or ``largest``), each inserted waypoint adds
    # one round of at most ``largest``
    return math.ceil(rest / largest - 1e-12)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("records", type=Path)
    parser.add_argument("--seed", type=int, default=7, help="random_tasks.py's --seed")
    parser.add_argument("--views", type=int, default=800)
    parser.add_argument("--min-inserted", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="one JSON line per task")
    args = parser.parse_args()
    records = [json.loads(line) for line in args.records.read_text().splitlines()]
    wanted = {
        int(r["index"]): r
        for r in records
        if r["interpolation"] == "joint_sequential"
        and r["outcome"] != "direct"
        and "inserted" in r
        and int(r["inserted"]) >= args.min_inserted
    }
    stream = np.random.default_rng(args.seed)
    rng = np.random.default_rng(0)
    table: collections.Counter[tuple[int, int]] = collections.Counter()
    base_table: collections.Counter[tuple[int, int]] = collections.Counter()
    below = 0
    unplanned = 0
    rows = []
    for i in range(max(wanted, default=-1) + 1):
        try:
            task = random_task(stream, ROBOT, INTERPOLATIONS)
        except VisWayError:
            continue
        if i not in wanted:
            continue
        assert task.joint_order is None  # the base moves first
        checker, lim = task.checker(), task.robot.limits
        try:
            waypoints = plan(task).waypoints
        except NoVisiblePlanError:  # the 2 s budget ran out this time (a loaded machine)
            unplanned += 1
            continue
        best = np.maximum(
            largest_sweeps(task, args.views, rng), plan_sweeps(checker, waypoints, lim)
        )
        q0 = task.q_initial
        first = sweeps(checker, q0, lim.lower, lim.upper)
        best = np.maximum(best, first)
        n = q0.shape[0]
        bounds = []
        for goal in task.robot.ik_solutions(task.pose_chain().flange_in_base_desired):
            if not (lim.within(goal[None]) and checker.margins(goal[None])[0] >= 0.0):
                continue
            last = sweeps(checker, goal, lim.lower, lim.upper)
            best_g = np.maximum(best, last)
            turn = np.degrees(goal - q0)
            per_joint = []
            for j in range(n):
                k = 0 if turn[j] >= 0.0 else 1
                start = float(first[j, k]) if j == 0 else None
                # the last joint's last move ends at the goal: within the goal's sweep back
                end = float(last[j, 1 - k]) if j == n - 1 else None
                need = rounds_needed(float(turn[j]), float(best_g[j, k]), start)
                if end is not None:
                    need = min(need, rounds_needed(float(turn[j]), float(best_g[j, k]), end))
                per_joint.append(need)
            base = per_joint[0]
            bounds.append((max(per_joint), base, int(np.argmax(per_joint)), turn, best_g))
        bound, base, joint, turn, largest = min(bounds, key=lambda b: (b[0], b[1]))
        base_bound = min(b[1] for b in bounds)
        inserted = waypoints.shape[0] - 2
        below += inserted < bound
        table[(min(inserted, 5), min(bound, 5))] += 1
        base_table[(min(inserted, 5), min(base_bound, 5))] += 1
        rows.append(
            {
                "index": i,
                "inserted": inserted,
                "bound": bound,
                "base_bound": base_bound,
                "binding_joint": joint,
                "turn_deg": np.round(turn, 1).tolist(),
                "largest_sweep_deg": np.round(
                    largest[np.arange(n), (turn < 0).astype(int)], 1
                ).tolist(),
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    if args.out is not None:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    for name, counts in (("every joint", table), ("the base only", base_table)):
        print(f"inserted (5 = 5 or more) x bound from {name} (5 = 5 or more): tasks")
        for key in sorted(counts):
            print(f"  {key[0]} x {key[1]}: {counts[key]}")
    tail = [r for r in rows if r["inserted"] >= 4]
    print(
        f"{len(rows)} plans ({unplanned} not planned again); {below} with fewer inserted "
        "waypoints than their bound; "
        f"{len(tail)} with 4 or more, of which {sum(r['bound'] >= 4 for r in tail)} have a "
        f"bound of 4 or more and {sum(r['bound'] >= 3 for r in tail)} of 3 or more"
    )


if __name__ == "__main__":
    main()
