"""Plan many random reachable tasks; count how each ended; write docs/random-tasks.md.

Every returned plan is re-checked independently (reference FK, 10x the frame rate). Any
exception that is not a VisWayError, or a plan that fails the re-check, is a bug and is
listed. Run: ``python scripts/random_tasks.py --count 10000``.
"""

from __future__ import annotations

import argparse
import collections
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
from visway.errors import VisWayError  # noqa: E402
from visway.kinematics.robot import Robot  # noqa: E402
from visway.planning.planner import plan  # noqa: E402
from visway.planning.verify import verify_motion  # noqa: E402
from visway.testing import random_task  # noqa: E402
from visway.trajectory import make_interpolator  # noqa: E402

ROBOT = Robot.a465()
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
    parser.add_argument("--count", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "random-tasks.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    counts: collections.Counter[str] = collections.Counter()
    per_interp: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    bugs: list[str] = []
    waypoint_counts: collections.Counter[int] = collections.Counter()
    start = time.perf_counter()
    for i in range(args.count):
        try:
            task = random_task(rng, ROBOT, INTERPOLATIONS)
        except VisWayError as exc:
            counts[f"task rejected at construction: {type(exc).__name__}"] += 1
            continue
        interp = task.interpolation
        try:
            result = plan(task)
        except VisWayError as exc:
            key = f"typed failure: {type(exc).__name__}"
            if getattr(exc, "reason", None):
                key += f" ({exc.reason})"  # type: ignore[attr-defined]
            counts[key] += 1
            per_interp[interp][key.split(" (")[0]] += 1
            continue
        except Exception:
            bugs.append(f"task {i}: {traceback.format_exc(limit=3)}")
            counts["BUG: untyped exception"] += 1
            continue
        check = verify_motion(
            task.robot,
            task.camera,
            task.checker().points_in_base,
            make_interpolator(task.interpolation, task.robot),
            result.waypoints,
            10.0,
        )
        if not check.passed:
            bugs.append(f"task {i}: plan failed the re-check (margin {check.min_margin_px})")
            counts["BUG: plan fails re-check"] += 1
            continue
        kind = "planned directly" if result.waypoint_count == 2 else "planned with waypoints"
        counts[kind] += 1
        per_interp[interp][kind] += 1
        if result.waypoint_count > 2:
            waypoint_counts[result.waypoint_count - 2] += 1
    elapsed = time.perf_counter() - start
    lines = [
        "# Random tasks",
        "",
        f"`python scripts/random_tasks.py --count {args.count} --seed {args.seed}`: "
        f"{args.count} random reachable tasks on the A465 (random start, goal camera placed by a "
        "random joint offset and aimed at the object with a random roll, random box, lens "
        "3.5-8 mm, random interpolation), planned with the default options (re-check at 10x).",
        f"Every returned plan was re-checked once more independently. Run time {elapsed:.0f} s.",
        "",
        "| outcome | tasks |",
        "| --- | --- |",
        *(f"| {k} | {v} |" for k, v in sorted(counts.items())),
        "",
        "Inserted waypoints (plans with waypoints): "
        + ", ".join(f"{k}: {v}" for k, v in sorted(waypoint_counts.items())),
        "",
        "| interpolation | "
        + " | ".join(sorted({k for c in per_interp.values() for k in c}))
        + " |",
    ]
    keys = sorted({k for c in per_interp.values() for k in c})
    lines.append("| --- |" + " --- |" * len(keys))
    for interp in sorted(per_interp):
        lines.append(f"| {interp} | " + " | ".join(str(per_interp[interp][k]) for k in keys) + " |")
    lines += ["", f"Bugs found: {len(bugs)}", *bugs]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
