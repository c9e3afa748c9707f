"""Plan from image points: both object poses estimated from pixel correspondences (PnP).

Reads the model points and the two images' points from ``examples/images/`` and plans the
side-view task with the estimated poses. Run: ``python examples/python/plan_from_images.py``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from visway import load_scenario, plan
from visway.io.image_points import load_task_views

IMAGES = Path(__file__).resolve().parent.parent / "images"

task = load_scenario(IMAGES.parent / "side_view.toml").task
initial, desired, report = load_task_views(
    task.camera,
    IMAGES / "model.csv",
    IMAGES / "initial.csv",
    IMAGES / "reference.csv",
    2.0,  # largest accepted reprojection error [px]
)
print(report.summary())
task = dataclasses.replace(task, object_in_camera_initial=initial, object_in_camera_desired=desired)
result = plan(task)
print(f"chosen IK solution {result.chosen_index}, {result.waypoint_count} waypoints")
print(f"smallest margin: {result.min_margin_px:.1f} px")
