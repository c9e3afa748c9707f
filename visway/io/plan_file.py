"""The ``visway.plan/1`` JSON format: writing plans atomically and reading them back."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from visway.errors import PlanFileError, RobotModelError
from visway.io.atomic import write_atomic
from visway.io.obstacle_fields import scene_record
from visway.io.plan_controller import VISWAY_VERSION, controller_record
from visway.io.plan_reader import PLAN_FORMAT, ROBOT_SOURCES, PlanDocument, load_plan_file
from visway.io.urdf_files import urdf_record
from visway.kinematics.models import KNOWN_ROBOTS, robot_urdf
from visway.kinematics.robot import A465_URDF, Robot
from visway.planning.results import Plan
from visway.planning.task import Task
from visway.vision.pose_estimation import ViewEstimates

__all__ = [
    "PLAN_FORMAT",
    "ROBOT_SOURCES",
    "PlanDocument",
    "load_plan_file",
    "plan_to_dict",
    "robot_source",
    "write_plan",
]


_LIMIT_KEYS = ("lower", "upper", "velocity", "acceleration")


def _num(value: float | None) -> float | None:
    """JSON-safe number: non-finite values become null."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def robot_source(robot: Robot) -> str:
    """Where a robot comes from, one of :data:`ROBOT_SOURCES`.

    ``"builtin"`` for the bundled A465 URDF, ``"example-robot-data"`` for a robot named
    after a known ``example-robot-data`` arm whose URDF is that arm's
    (:meth:`Robot.from_name`), ``"urdf"`` otherwise.
    """
    path = robot.urdf_path
    if path is not None and path == A465_URDF.resolve():
        return "builtin"
    if path is not None and robot.name in KNOWN_ROBOTS:
        try:
            if robot_urdf(robot.name).resolve() == path.resolve():
                return "example-robot-data"
        except RobotModelError:
            pass
    return "urdf"


def _joint_order(task: Task) -> list[int] | None:
    """The joint order of a ``joint_sequential`` task, 1-based as in scenario files."""
    if task.interpolation != "joint_sequential":
        return None
    order = task.joint_order if task.joint_order is not None else range(task.robot.dof)
    return [int(i) + 1 for i in order]


def plan_to_dict(
    plan: Plan,
    task: Task,
    *,
    pose_estimation: ViewEstimates | None = None,
    plan_dir: str | Path | None = None,
) -> dict[str, Any]:
    """The plan as a ``visway.plan/1`` document (JSON-ready dict).

    For a URDF robot (``robot.source = "urdf"``) the document records the URDF's SHA-256
    and its visual meshes' (:func:`visway.io.urdf_files.urdf_record`), and the URDF's path
    relative to ``plan_dir`` when it lies in that folder or below.

    Args:
        plan: The plan.
        task: Its task.
        pose_estimation: The image-based pose estimates, when the views came from images.
        plan_dir: The folder the plan file goes to; None records absolute URDF paths.

    Returns:
        The document.
    """
    robot, camera = task.robot, task.camera
    source = robot_source(robot)
    doc: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "visway_version": VISWAY_VERSION,
        "task": task.name,
        "robot": {
            "name": robot.name,
            "builtin": robot.name if robot.urdf_path == A465_URDF.resolve() else None,
            "source": source,
            "urdf": str(robot.urdf_path) if robot.urdf_path else None,
            "flange_frame": robot.flange_frame,
            "camera_in_flange": robot.camera_in_flange.tolist(),
            "limits": {
                "lower": robot.limits.lower.tolist(),
                "upper": robot.limits.upper.tolist(),
                "velocity": robot.limits.velocity.tolist(),
                "acceleration": robot.limits.acceleration.tolist(),
            },
        },
        "camera": {
            "width": camera.width,
            "height": camera.height,
            "fx": camera.fx,
            "fy": camera.fy,
            "cx": camera.cx,
            "cy": camera.cy,
            "margin_px": camera.margin_px,
            "fps": camera.fps,
            "near_m": camera.near_m,
        },
        "target": {
            "object_in_base": plan.object_in_base.tolist(),
            "boxes": [
                {"center_in_object": b.center_in_object.tolist(), "size": b.size.tolist()}
                for b in task.target.boxes
            ],
        },
        "interpolation": plan.interpolation,
        "joint_order": _joint_order(task),
        "q_initial": task.q_initial.tolist(),
        "waypoints": plan.waypoints.tolist(),
        "samples": {"t": plan.trajectory.t.tolist(), "q": plan.trajectory.q.tolist()},
        "candidates": [
            {
                "index": c.index,
                "q": c.q.tolist(),
                "within_limits": c.within_limits,
                "visible": c.visible,
                "min_margin_px": _num(c.min_margin_px),
                "joint_distance": c.joint_distance,
                "verdict": c.verdict,
                "first_exit_time_s": _num(c.first_exit_time_s),
                "detail": c.detail,
            }
            for c in plan.candidates
        ],
        "chosen_candidate": plan.chosen_index,
        "visible": plan.visible,
        "min_margin_px": _num(plan.min_margin_px),
    }
    if source == "urdf" and robot.urdf_path is not None:
        doc["robot"].update(
            urdf_record(robot.urdf_path, None if plan_dir is None else Path(plan_dir))
        )
    if plan.margin is not None:
        doc["margin"] = plan.margin.to_dict()
    if task.scene is not None:
        doc["scene"] = scene_record(task.scene)
    if plan.scene_clearance is not None:
        doc["scene_clearance"] = plan.scene_clearance.to_dict()
    if plan.certificate is not None:
        doc["certificate"] = plan.certificate.to_dict()
    if plan.uncertainty is not None:
        doc["uncertainty"] = plan.uncertainty.to_dict()
    doc["controller"] = controller_record(task, plan)
    doc["planning"] = {
        "strategy": plan.strategy,
        "attempts": [a.to_dict() for a in plan.attempts],
        "seed": plan.seed,
        "time_s": _num(plan.planning_time_s),
        "search": plan.extra.get("search"),
        "optimised_from": plan.extra.get("optimised_from"),
        "compile_s": _num(plan.extra.get("compile_s", 0.0)),
    }
    if plan.ibvs is not None:
        ib = plan.ibvs
        doc["ibvs"] = {
            "outcome": ib.outcome,
            "iterations": ib.iterations,
            "path_points": ib.path_points,
            "min_singular_value": ib.min_singular_value,
            "final_pixel_error_px": ib.final_pixel_error,
            "goal_candidate": ib.goal_index,
            "damping": ib.damping,
        }
    if pose_estimation is not None:
        doc["pose_estimation"] = pose_estimation.to_dict()
    if plan.verification is not None:
        v = plan.verification
        doc["verification"] = {
            "factor": v.factor,
            "samples": v.samples,
            "min_margin_px": _num(v.min_margin_px),
            "worst_time_s": v.worst_time_s,
            "within_limits": v.within_limits,
            "within_velocity": v.within_velocity,
            "passed": v.passed,
        }
        if task.scene is not None:
            doc["verification"].update(
                occluded_samples=v.occluded_samples, colliding_samples=v.colliding_samples
            )
    return doc


def write_plan(
    path: str | Path,
    plan: Plan,
    task: Task,
    *,
    force: bool = False,
    pose_estimation: ViewEstimates | None = None,
) -> Path:
    """Write ``plan.json`` atomically (:func:`visway.io.atomic.write_atomic`).

    The file gets mode ``0o666`` minus the umask, as with any other tool.

    Args:
        path: Destination file.
        plan: The plan.
        task: Its task.
        force: Overwrite an existing file.
        pose_estimation: Image-based pose estimates to record.

    Returns:
        The path written.

    Raises:
        PlanFileError: The file exists and ``force`` is False.
    """
    dest = Path(path)
    if dest.exists() and not force:
        raise PlanFileError(
            f"{dest} exists; pass force (--force) to overwrite it",
            received=str(dest),
            expected="a new path or --force",
        )
    document = plan_to_dict(plan, task, pose_estimation=pose_estimation, plan_dir=dest.parent)
    text = json.dumps(document, indent=1, allow_nan=False)
    return write_atomic(dest, text + "\n")
