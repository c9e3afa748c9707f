"""Plan a scenario file and print every IK candidate of the goal.

Run from the repository root: ``python examples/python/plan_scenario.py``
(or give another scenario: ``python examples/python/plan_scenario.py my.toml``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from visway import load_scenario, plan

HERE = Path(__file__).resolve().parent
scenario = sys.argv[1] if len(sys.argv) > 1 else str(HERE.parent / "side_view.toml")

task = load_scenario(scenario).task
result = plan(task)

print(f"{task.name}: {task.interpolation}, {len(result.candidates)} IK candidates")
for c in result.candidates:
    margin = "-" if c.min_margin_px is None else f"{c.min_margin_px:7.1f} px"
    chosen = "  <- chosen" if c.index == result.chosen_index else ""
    print(
        f"  #{c.index}: {c.verdict:<16} distance {c.joint_distance:5.2f} rad, "
        f"margin {margin}{chosen}"
    )
print(f"waypoints (deg):\n{np.degrees(result.waypoints).round(1)}")
print(f"smallest margin along the motion: {result.min_margin_px:.1f} px")
