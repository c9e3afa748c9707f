"""Plan many random reachable tasks; count how each ended; write docs/random-tasks.md.

Every returned plan is re-checked independently (reference FK, 10x the frame rate). Any
exception that is not a VisWayError, or a plan that fails the re-check, is a bug and is
listed. Per interpolation: planned directly, planned by each strategy, typed failures by
reason, inserted waypoints and planning time. The tasks that needed waypoints, had an
in-limit goal and were not planned are planned again with a ``--larger`` times larger
budget (at most ``--larger-count`` of them), to see how many plans the default budget
missed. Run: ``python scripts/random_tasks.py --count 10000``.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
import traceback
from dataclasses import replace
from pathlib import Path

import numpy as np

from visway.errors import NoVisiblePlanError, VisWayError
from visway.kinematics.robot import Robot
from visway.planning.options import STRATEGY_NAMES, PlannerOptions
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.testing import random_task

ROOT = Path(__file__).resolve().parents[1]
ROBOT = Robot.a465()
INTERPOLATIONS = [
    "joint_linear",
    "lspb",
    "quintic",
    "hermite",
    "joint_sequential",
    "cartesian_linear",
]


def _stats(values: list[float], fmt: str) -> str:
    if not values:
        return "-"
    arr = np.array(values)
    return f"{np.median(arr):{fmt}} / {np.percentile(arr, 95):{fmt}}"


def _waypoint_stats(values: list[int]) -> str:
    if not values:
        return "-"
    arr = np.array(values)
    return f"{arr.mean():.2f} / {np.percentile(arr, 95):.0f} / {arr.max()}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--larger", type=float, default=10.0)
    parser.add_argument("--larger-count", type=int, default=40)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "random-tasks.md")
    parser.add_argument(
        "--only",
        action="append",
        choices=INTERPOLATIONS,
        help="plan only the tasks of this interpolation (the same task stream; repeatable)",
    )
    parser.add_argument(
        "--optimise-time", type=float, default=None, help="SamplingOptions.optimise_time_s [s]"
    )
    parser.add_argument(
        "--records",
        type=Path,
        default=None,
        help="also write one JSON line per planned or failed task (index, interpolation, "
        "outcome, inserted waypoints, time [s]) to this file",
    )
    args = parser.parse_args()
    options = PlannerOptions()
    if args.optimise_time is not None:
        options = replace(
            options, sampling=replace(options.sampling, optimise_time_s=args.optimise_time)
        )
    rng = np.random.default_rng(args.seed)
    counts: collections.Counter[str] = collections.Counter()
    per_interp: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    inserted: dict[str, list[int]] = collections.defaultdict(list)
    times: dict[str, list[float]] = collections.defaultdict(list)
    missed: list[Task] = []
    bugs: list[str] = []
    records: list[dict[str, object]] = []
    start = time.perf_counter()
    for i in range(args.count):
        try:
            task = random_task(rng, ROBOT, INTERPOLATIONS)
        except VisWayError as exc:
            counts[f"task rejected at construction: {type(exc).__name__}"] += 1
            continue
        interp = task.interpolation
        if args.only and interp not in args.only:
            continue
        t0 = time.perf_counter()
        try:
            result = plan(task, options)
        except NoVisiblePlanError as exc:
            counts[f"typed failure: {exc.reason}"] += 1
            per_interp[interp][f"failed: {exc.reason}"] += 1
            records.append(
                {
                    "index": i,
                    "interpolation": interp,
                    "outcome": f"failed: {exc.reason}",
                    "time_s": time.perf_counter() - t0,
                }
            )
            if exc.reason not in ("no_candidate_in_limits", "all_candidates_lose_target"):
                missed.append(task)
                times[interp].append(time.perf_counter() - t0)
                times["all"].append(time.perf_counter() - t0)
            continue
        except VisWayError as exc:
            counts[f"typed failure: {type(exc).__name__}"] += 1
            per_interp[interp][f"failed: {type(exc).__name__}"] += 1
            continue
        except Exception:
            bugs.append(f"task {i}: {traceback.format_exc(limit=3)}")
            counts["BUG: untyped exception"] += 1
            continue
        elapsed = time.perf_counter() - t0
        check = verify_motion(
            task.robot,
            task.camera,
            task.checker().points_in_base,
            task.interpolator(),
            result.waypoints,
            10.0,
        )
        if not check.passed or not (result.margin is not None and result.margin.visible):
            bugs.append(f"task {i}: plan failed the re-check (margin {check.min_margin_px})")
            counts["BUG: plan fails re-check"] += 1
            continue
        counts[f"planned: {result.strategy}"] += 1
        records.append(
            {
                "index": i,
                "interpolation": interp,
                "outcome": result.strategy,
                "inserted": result.waypoint_count - 2,
                "time_s": elapsed,
            }
        )
        per_interp[interp][result.strategy] += 1
        if result.strategy != "direct":
            for key in (interp, "all"):
                inserted[key].append(result.waypoint_count - 2)
                times[key].append(elapsed)
    elapsed_all = time.perf_counter() - start
    needs = {
        k: sum(v for s, v in c.items() if s != "direct" and s.split(": ")[-1] not in _EASY)
        for k, c in per_interp.items()
    }
    planned = {k: sum(c[s] for s in STRATEGY_NAMES[1:]) for k, c in per_interp.items()}
    more, larger_t = _rerun(missed[: args.larger_count], options, args.larger)
    keys = sorted({k for c in per_interp.values() for k in c}, key=_order)
    total_need = sum(needs.values())
    total_planned = sum(planned.values())
    lines = [
        "# Random tasks",
        "",
        f"`python scripts/random_tasks.py --count {args.count} --seed {args.seed}"
        + "".join(f" --only {k}" for k in args.only or ())
        + ("" if args.optimise_time is None else f" --optimise-time {args.optimise_time:g}")
        + "`: "
        f"{args.count} random reachable tasks on the A465 (random start, goal camera placed by a "
        "random joint offset and aimed at the object with a random roll, random box, lens "
        "3.5-8 mm, random interpolation), planned with the default options (strategies "
        f"{', '.join(options.strategies)}; time budget {options.time_budget_s:g} s; seed "
        f"{options.seed}). Every plan was re-checked once more independently at 10x. "
        f"Run time {elapsed_all:.0f} s on this machine (2 cores, one used).",
        "",
        "| outcome | tasks |",
        "| --- | --- |",
        *(f"| {k} | {v} |" for k, v in sorted(counts.items())),
        "",
        f"Tasks that needed waypoints and had an in-limit goal: {total_need}; planned: "
        f"{total_planned} ({100.0 * total_planned / max(total_need, 1):.1f} %).",
        "",
        f"Of the {len(missed)} not planned, {min(len(missed), args.larger_count)} were planned "
        f"again with a {args.larger:g}x larger budget ({args.larger * options.time_budget_s:g} s):"
        f" {more} more planned (median time {larger_t}).",
        "",
        "| interpolation | " + " | ".join(keys) + " | planned / needed | inserted waypoints "
        "(mean / p95 / max) | planning time [s] (median / p95) |",
        "| --- |" + " --- |" * (len(keys) + 3),
    ]
    for interp in sorted(per_interp):
        c = per_interp[interp]
        lines.append(
            f"| {interp} | "
            + " | ".join(str(c[k]) for k in keys)
            + f" | {planned[interp]} / {needs[interp]} | {_waypoint_stats(inserted[interp])} | "
            f"{_stats(times[interp], '.3f')} |"
        )
    lines += [
        "",
        f"All interpolations: inserted waypoints (mean / p95 / max) "
        f"{_waypoint_stats(inserted['all'])}; planning time of the tasks that needed waypoints "
        f"(median / p95) {_stats(times['all'], '.3f')} s.",
        "",
        f"Bugs found: {len(bugs)}",
        *bugs,
    ]
    args.out.write_text("\n".join(lines) + "\n")
    if args.records is not None:
        args.records.write_text("".join(json.dumps(r) + "\n" for r in records))
    print("\n".join(lines))


#: Outcomes of tasks that did not need (or could not have) waypoints.
_EASY = ("direct", "no_candidate_in_limits", "UnreachablePoseError", "all_candidates_lose_target")


def _order(key: str) -> tuple[int, str]:
    rank = {s: i for i, s in enumerate(STRATEGY_NAMES)}
    return (rank.get(key, len(rank)), key)


def _rerun(tasks: list[Task], options: PlannerOptions, larger: float) -> tuple[int, str]:
    bigger = replace(options, time_budget_s=options.time_budget_s * larger)
    found = 0
    spent: list[float] = []
    for task in tasks:
        t0 = time.perf_counter()
        try:
            plan(task, bigger)
            found += 1
        except VisWayError:
            pass
        spent.append(time.perf_counter() - t0)
    return found, (f"{np.median(spent):.1f} s" if spent else "-")


if __name__ == "__main__":
    main()
