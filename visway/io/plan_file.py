"""The ``visway.plan/1`` JSON format: writing plans atomically and reading them back."""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from visway.camera import Camera
from visway.errors import PlanFileError, RobotModelError, VisWayError
from visway.planning.plan import Plan
from visway.planning.task import Task
from visway.pose_estimation import ViewEstimates
from visway.robot import A465_URDF, Robot
from visway.robots import KNOWN_ROBOTS, robot_urdf
from visway.target import Box, Target
from visway.trajectory import INTERPOLATION_NAMES

__all__ = [
    "PLAN_FORMAT",
    "ROBOT_SOURCES",
    "PlanDocument",
    "load_plan_file",
    "plan_to_dict",
    "robot_source",
    "write_plan",
]

PLAN_FORMAT = "visway.plan/1"
FloatArray = NDArray[np.float64]

#: Values of ``robot.source``: how the plan's robot is re-created.
ROBOT_SOURCES = ("builtin", "example-robot-data", "urdf")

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


def plan_to_dict(
    plan: Plan, task: Task, *, pose_estimation: ViewEstimates | None = None
) -> dict[str, Any]:
    """The plan as a ``visway.plan/1`` document (JSON-ready dict).

    Args:
        plan: The plan.
        task: Its task.
        pose_estimation: The image-based pose estimates, when the views came from images.

    Returns:
        The document.
    """
    robot, camera = task.robot, task.camera
    doc: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "task": task.name,
        "robot": {
            "name": robot.name,
            "builtin": robot.name if robot.urdf_path == A465_URDF.resolve() else None,
            "source": robot_source(robot),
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
    return doc


def write_plan(
    path: str | Path,
    plan: Plan,
    task: Task,
    *,
    force: bool = False,
    pose_estimation: ViewEstimates | None = None,
) -> Path:
    """Write ``plan.json`` atomically (temporary file then rename).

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
    dest.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(
        plan_to_dict(plan, task, pose_estimation=pose_estimation), indent=1, allow_nan=False
    )
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", dir=dest.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return dest


@dataclass(frozen=True)
class PlanDocument:
    """A plan file read back: enough to re-create and re-check the motion.

    Attributes:
        robot: The robot (URDF and mount from the file).
        camera: The camera.
        target: The boxes.
        object_in_base: (4, 4) object pose in the base frame.
        interpolation: Interpolation name.
        waypoints: (M, n) joints [rad].
        t: (N,) sample times [s].
        q: (N, n) samples [rad].
        visible: What the file claims.
        raw: The parsed JSON.
    """

    robot: Robot
    camera: Camera
    target: Target
    object_in_base: FloatArray = field(repr=False)
    interpolation: str
    waypoints: FloatArray = field(repr=False)
    t: FloatArray = field(repr=False)
    q: FloatArray = field(repr=False)
    visible: bool
    raw: dict[str, Any] = field(repr=False)


def _array(value: Any, key: str, ndim: int) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PlanFileError(f"{key}: must be numeric", received=value, expected="numbers") from exc
    if arr.ndim != ndim or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise PlanFileError(
            f"{key}: must be a finite {ndim}-D numeric array",
            received=arr.shape,
            expected=f"{ndim}-D finite array",
        )
    return arr


def load_plan_file(path: str | Path) -> PlanDocument:
    """Read and validate a ``visway.plan/1`` file.

    The robot is re-created as it was planned on: the built-in A465, an
    ``example-robot-data`` arm by name (``robot.source``) or the URDF file, with the
    recorded tip frame, camera mount and joint limits (``robot.limits``; files without
    them get the model's).

    Raises:
        PlanFileError: Not a file, not JSON, wrong format tag, missing keys, bad values, or
            the URDF (or ``example-robot-data`` robot) it names is missing.
    """
    file = Path(path)
    if not file.is_file():
        raise PlanFileError(
            f"plan file not found: {file}",
            received=str(file),
            expected="an existing visway.plan/1 file",
        )
    try:
        raw = json.loads(file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlanFileError(
            f"{file} is not JSON: {exc}", received=str(file), expected="JSON"
        ) from exc
    if not isinstance(raw, dict) or raw.get("format") != PLAN_FORMAT:
        got = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise PlanFileError(
            f"{file} is not a {PLAN_FORMAT} file (format: {got!r})",
            received=got,
            expected=PLAN_FORMAT,
        )
    try:
        return _parse(raw)
    except PlanFileError:
        raise
    except VisWayError as exc:
        raise PlanFileError(f"{file}: {exc}", received=exc.received, expected=exc.expected) from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanFileError(
            f"{file}: malformed plan ({exc!r})", received=str(exc), expected=PLAN_FORMAT
        ) from exc


def _limits(robot_raw: dict[str, Any]) -> dict[str, FloatArray]:
    """The recorded joint limits as :class:`Robot` arguments (none in old files)."""
    limits = robot_raw.get("limits")
    if limits is None:
        return {}
    if not isinstance(limits, dict):
        raise PlanFileError("robot.limits: must be an object", received=limits, expected="object")
    return {
        key: _array(limits[key], f"robot.limits.{key}", 1) for key in _LIMIT_KEYS if key in limits
    }


def _robot(robot_raw: Any) -> Robot:
    """Re-create the plan's robot: its source, tip frame, camera mount and limits."""
    if not isinstance(robot_raw, dict):
        raise PlanFileError("robot: must be an object", received=robot_raw, expected="object")
    mount = _array(robot_raw["camera_in_flange"], "robot.camera_in_flange", 2)
    limits = _limits(robot_raw)
    source = robot_raw.get("source")
    if source is not None and source not in ROBOT_SOURCES:
        raise PlanFileError(
            f"robot.source: {source!r} is not one of {', '.join(ROBOT_SOURCES)}",
            received=source,
            expected=ROBOT_SOURCES,
        )
    if robot_raw.get("builtin") == "crs_a465":
        return Robot.a465(mount, **limits)
    if source == "example-robot-data":  # an unknown name raises, listing the known ones
        flange = robot_raw.get("flange_frame")
        tip = None if flange is None else str(flange)
        return Robot.from_name(str(robot_raw.get("name")), tip, mount, **limits)
    urdf = robot_raw.get("urdf")
    if not isinstance(urdf, str) or not Path(urdf).is_file():
        raise PlanFileError(
            f"robot.urdf: the URDF {urdf!r} named by the plan is missing",
            received=urdf,
            expected="an existing URDF file",
        )
    kwargs: dict[str, Any] = dict(limits)
    if isinstance(robot_raw.get("name"), str):
        kwargs["name"] = robot_raw["name"]
    return Robot.from_urdf(urdf, str(robot_raw.get("flange_frame", "flange")), mount, **kwargs)


def _parse(raw: dict[str, Any]) -> PlanDocument:
    robot = _robot(raw["robot"])
    cam = raw["camera"]
    camera = Camera(
        width=int(cam["width"]),
        height=int(cam["height"]),
        fx=cam["fx"],
        fy=cam["fy"],
        cx=cam["cx"],
        cy=cam["cy"],
        fps=cam["fps"],
        margin_px=cam["margin_px"],
        near_m=cam.get("near_m", 0.01),
    )
    target_raw = raw["target"]
    boxes = tuple(
        Box(
            np.array(b["size"], dtype=np.float64),
            _array(b["center_in_object"], "target.boxes.center_in_object", 2),
        )
        for b in target_raw["boxes"]
    )
    target = Target(boxes)
    object_in_base = _array(target_raw["object_in_base"], "target.object_in_base", 2)
    interpolation = raw["interpolation"]
    if interpolation not in INTERPOLATION_NAMES:
        raise PlanFileError(
            f"interpolation: {interpolation!r} is not one of {', '.join(INTERPOLATION_NAMES)}",
            received=interpolation,
            expected=INTERPOLATION_NAMES,
        )
    waypoints = _array(raw["waypoints"], "waypoints", 2)
    samples = raw["samples"]
    t = _array(samples["t"], "samples.t", 1)
    q = _array(samples["q"], "samples.q", 2)
    for name, arr in (("waypoints", waypoints), ("samples.q", q)):
        if arr.shape[1] != robot.dof:
            raise PlanFileError(
                f"{name}: rows must have {robot.dof} joints",
                received=arr.shape,
                expected=("N", robot.dof),
            )
    if t.shape[0] != q.shape[0]:
        raise PlanFileError(
            "samples: t and q differ in length",
            received=(t.shape[0], q.shape[0]),
            expected="equal lengths",
        )
    visible = raw["visible"]
    if not isinstance(visible, bool):
        raise PlanFileError("visible: must be true or false", received=visible, expected="boolean")
    return PlanDocument(
        robot, camera, target, object_in_base, interpolation, waypoints, t, q, visible, raw
    )
