"""Planning time per strategy and inserted waypoints per interpolation over random tasks.

Plans ``--count`` random A465 tasks (``visway.testing.random_task``, every interpolation)
with the default options and prints, per strategy that planned (joint-space interpolations
and ``cartesian_linear`` apart), the median and 95th percentile of the whole ``plan()``
time (and over all interpolations together), and per interpolation the inserted waypoints
(mean / p95 / max). Time Numba spends compiling kernels (a cold cache, the first plans after
a change of the kernel file) is left out, and its total printed. Run it on two checkouts in
the same session to compare them (``PYTHONPATH=<checkout> python scripts/strategy_times.py``).
Run:
``python scripts/strategy_times.py --count 1500 --seed 21``.
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from visway.errors import NoVisiblePlanError, VisWayError
from visway.kinematics.robot import Robot
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.testing import random_task

INTERPOLATIONS = [
    "joint_linear",
    "lspb",
    "quintic",
    "hermite",
    "joint_sequential",
    "cartesian_linear",
]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=21)
    args = parser.parse_args()
    robot = Robot.a465()
    rng = np.random.default_rng(args.seed)
    times: dict[tuple[str, str], list[float]] = collections.defaultdict(list)
    inserted: dict[str, list[int]] = collections.defaultdict(list)
    compiling = 0.0
    for _ in range(args.count):
        try:
            task = random_task(rng, robot, INTERPOLATIONS)
        except VisWayError:
            continue
        kind = "cartesian_linear" if task.interpolation == "cartesian_linear" else "joint space"
        t0 = time.perf_counter()
        try:
            result = plan(task, PlannerOptions())
        except (NoVisiblePlanError, VisWayError):
            continue
        compiled = float(result.extra.get("compile_s", 0.0))  # a cold kernel cache
        compiling += compiled
        elapsed = time.perf_counter() - t0 - compiled
        times[(kind, result.strategy)].append(elapsed)
        times[("all", result.strategy)].append(elapsed)
        if result.strategy != "direct":
            for key in (task.interpolation, "all"):
                inserted[key].append(result.waypoint_count - 2)
    if compiling > 0.0:
        print(f"(kernel compilation left out of the times: {compiling:.1f} s)\n")
    print("| interpolations | strategy | plans | median [ms] | p95 [ms] |")
    print("| --- | --- | --- | --- | --- |")
    for (kind, strategy), values in sorted(times.items()):
        arr = np.array(values) * 1e3
        print(
            f"| {kind} | {strategy} | {arr.size} | {np.median(arr):.0f} | "
            f"{np.percentile(arr, 95):.0f} |"
        )
    print()
    print("| interpolation | plans with waypoints | inserted mean / p95 / max |")
    print("| --- | --- | --- |")
    for key, values in sorted(inserted.items()):
        arr = np.array(values)
        stats = f"{arr.mean():.2f} / {np.percentile(arr, 95):.0f} / {arr.max()}"
        print(f"| {key} | {arr.size} | {stats} |")


if __name__ == "__main__":
    main()
