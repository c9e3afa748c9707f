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
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.testing import random_task
from visway.typing import FloatArray
from visway.vision.visibility import VisibilityChecker

STEP_DEG = 0.5


def sweeps(checker: VisibilityChecker, q: FloatArray, lower: float, upper: float) -> FloatArray:
    """The base's sweep [deg] from ``q`` (n,) towards positive and negative turns, (2,)."""
    out = np.empty(2)
    turns = np.radians(np.arange(0.0, 180.0 + STEP_DEG, STEP_DEG))
    for k, sign in enumerate((1.0, -1.0)):
        Q = np.repeat(q[None], turns.size, axis=0)
        Q[:, 0] = q[0] + sign * turns
        ok = (Q[:, 0] >= lower) & (Q[:, 0] <= upper)
        ok[ok] = checker.margins(Q[ok]) >= 0.0
        last = turns.size - 1 if ok.all() else int(np.argmin(ok)) - 1  # last visible grid point
        out[k] = (last + 1) * STEP_DEG if last >= 0 else 0.0  # rounded up: the bound only drops
    return out


def largest_sweeps(task: Task, views: int, rng: np.random.Generator) -> FloatArray:
    """The largest sweeps [deg] (2,) over the visible configurations of random views."""
    checker, lim = task.checker(), task.robot.limits
    centre = checker.points_in_base.mean(axis=0)
    start = task.robot.camera_pose(task.q_initial)[:3, 3]
    d0 = float(np.linalg.norm(start - centre))
    flange_of_camera = inverse(task.robot.camera_in_flange)
    best = np.zeros(2)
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
                best = np.maximum(best, sweeps(checker, q, lim.lower[0], lim.upper[0]))
    return best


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
        best = largest_sweeps(task, args.views, rng)
        for w in waypoints[1:-1]:
            best = np.maximum(best, sweeps(checker, w, lim.lower[0], lim.upper[0]))
        first = sweeps(checker, task.q_initial, lim.lower[0], lim.upper[0])
        bounds = []
        for goal in task.robot.ik_solutions(task.pose_chain().flange_in_base_desired):
            if not lim.within(goal[None]):
                continue
            need = math.degrees(goal[0] - task.q_initial[0])
            k = 0 if need >= 0.0 else 1
            rest = abs(need) - first[k]
            least = 0 if rest <= 0.0 else math.ceil(rest / best[k]) if best[k] > 0 else 99
            bounds.append((least, abs(need), float(first[k]), float(best[k])))
        bound, need, first_sweep, largest = min(bounds)
        inserted = waypoints.shape[0] - 2
        below += inserted < bound
        table[(min(inserted, 5), min(bound, 5))] += 1
        rows.append(
            {
                "index": i,
                "inserted": inserted,
                "bound": bound,
                "turn_needed_deg": need,
                "start_sweep_deg": first_sweep,
                "largest_sweep_deg": largest,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    if args.out is not None:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    print("inserted (5 = 5 or more) x bound (5 = 5 or more): tasks")
    for key in sorted(table):
        print(f"  {key[0]} x {key[1]}: {table[key]}")
    tail = [r for r in rows if r["inserted"] >= 4]
    print(
        f"{len(rows)} plans ({unplanned} not planned again); {below} with fewer inserted "
        "waypoints than their bound; "
        f"{len(tail)} with 4 or more, of which {sum(r['bound'] >= 4 for r in tail)} have a "
        f"bound of 4 or more and {sum(r['bound'] >= 3 for r in tail)} of 3 or more"
    )


if __name__ == "__main__":
    main()
