"""Find random A465 tasks that only a later strategy plans, and freeze them as scenarios.

For each strategy after ``direct``, the first random task (seed 7 onwards) on which every
earlier strategy fails and that strategy plans is written to
``tests/scenarios/needs_<strategy>_<interpolation>.toml``. Run:
``python scripts/find_strategy_tasks.py --interpolation joint_linear``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from visway.errors import NoVisiblePlanError, VisWayError
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.options import STRATEGY_NAMES, PlannerOptions
from visway.planning.planner import plan
from visway.testing import random_task, task_to_toml

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--interpolation", default="joint_linear")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--tries", type=int, default=3000)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    robot = Robot.a465()
    wanted = list(STRATEGY_NAMES[2:])  # ibvs itself is the paper's, found everywhere
    for i in range(args.tries):
        if not wanted:
            break
        try:
            task = random_task(rng, robot, [args.interpolation])
            result = plan(task)
        except VisWayError:
            continue
        if result.strategy not in wanted:
            continue
        earlier = STRATEGY_NAMES[: STRATEGY_NAMES.index(result.strategy)]
        try:
            plan(task, PlannerOptions(strategies=earlier))
            continue  # an earlier strategy plans it after all
        except NoVisiblePlanError:
            pass
        name = f"needs_{result.strategy}_{args.interpolation}"
        path = ROOT / "tests" / "scenarios" / f"{name}.toml"
        comment = (
            f"Random task {i} (scripts/find_strategy_tasks.py, seed {args.seed}): strategies "
            f"{', '.join(earlier)} fail; {result.strategy} plans it "
            f"({result.waypoint_count - 2} inserted waypoints)."
        )
        path.write_text(task_to_toml(task, comment))
        again = plan(load_scenario(path).task)
        print(path, again.strategy, again.waypoint_count)
        wanted.remove(result.strategy)


if __name__ == "__main__":
    main()
