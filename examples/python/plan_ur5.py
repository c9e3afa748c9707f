"""Plan for a UR5 loaded by name from example-robot-data, built entirely in Python.

The camera looks down at a 12 cm cube; the goal views it from above and behind with a roll,
so every direct joint-linear move loses the cube and virtual IBVS inserts waypoints.
Run: ``python examples/python/plan_ur5.py``.
"""

from __future__ import annotations

import numpy as np

from visway import Box, Robot, Target, Task, plan, xc_hr70
from visway.geometry import rpy_deg, transform_from

mount = transform_from(np.eye(3), [0.0, 0.06, 0.04])  # camera_in_flange [m]
# tighter position limits than the URDF's +-360 deg; velocities from the URDF
ur5 = Robot.from_name(
    "ur5", camera_in_flange=mount, lower=np.radians([-180.0] * 6), upper=np.radians([180.0] * 6)
)

task = Task(
    robot=ur5,
    camera=xc_hr70(8.0),  # 8 mm lens
    target=Target((Box(np.array([0.12, 0.12, 0.12])),)),
    q_initial=np.radians([0.0, -95.0, 80.0, -75.0, -90.0, 0.0]),
    object_in_camera_initial=transform_from(rpy_deg(180.0, 0.0, -90.0), [0.0, 0.0, 0.42]),
    object_in_camera_desired=transform_from(
        rpy_deg(-175.3111, -15.6023, -49.4110), [0.0, 0.0, 0.49916]
    ),
    interpolation="joint_linear",
    name="ur5-by-name",
)
result = plan(task)
print(f"{ur5.name}: {ur5.dof} joints, {len(result.candidates)} IK candidates (numeric IK)")
print(f"{result.waypoint_count} waypoints, {result.trajectory.t[-1]:.2f} s of motion")
print(f"smallest margin: {result.min_margin_px:.1f} px; visible: {result.visible}")
