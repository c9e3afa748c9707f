"""Reading ``visway.plan/1`` files back, validated: unknown keys, types, shapes, the robot."""

from __future__ import annotations

import difflib
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from visway._files import parse_json, read_text_file
from visway.errors import InputFileError, PlanFileError, VisWayError
from visway.io._fields import joint_order_from_file
from visway.io.obstacle_fields import scene_from_record
from visway.io.plan_controller import read_controller
from visway.io.plausibility import check_plan_counts, check_plan_values
from visway.io.urdf_files import locate_urdf
from visway.kinematics.robot import Robot
from visway.trajectory import INTERPOLATION_NAMES, Interpolator, make_interpolator
from visway.trajectory.profiles import ControllerProfile
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.obstacles import Scene
from visway.vision.target import Box, Target
from visway.vision.uncertainty_set import ModelUncertainty

__all__ = ["KNOWN_KEYS", "PLAN_FORMAT", "ROBOT_SOURCES", "PlanDocument", "load_plan_file"]

PLAN_FORMAT = "visway.plan/1"

#: Values of ``robot.source``: how the plan's robot is re-created.
ROBOT_SOURCES = ("builtin", "example-robot-data", "urdf")
_LIMIT_KEYS = ("lower", "upper", "velocity", "acceleration")

#: Keys a plan file may hold, per table (what :func:`visway.io.plan_file.plan_to_dict` writes).
KNOWN_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "camera",
        "candidates",
        "certificate",
        "chosen_candidate",
        "controller",
        "format",
        "ibvs",
        "interpolation",
        "joint_order",
        "margin",
        "min_margin_px",
        "planning",
        "pose_estimation",
        "q_initial",
        "robot",
        "samples",
        "scene",
        "scene_clearance",
        "target",
        "task",
        "uncertainty",
        "verification",
        "visible",
        "visway_version",
        "waypoints",
    ),
    "robot": (
        "builtin",
        "camera_in_flange",
        "flange_frame",
        "limits",
        "mesh_sha256",
        "name",
        "source",
        "urdf",
        "urdf_sha256",
    ),
    "camera": ("cx", "cy", "fps", "fx", "fy", "height", "margin_px", "near_m", "width"),
    "target": ("boxes", "object_in_base"),
    "samples": ("q", "t"),
    "planning": (
        "attempts",
        "compile_s",
        "optimised_from",
        "search",
        "seed",
        "strategy",
        "time_s",
    ),
    "margin": (
        "checked_min_margin_px",
        "instants",
        "method",
        "min_margin_px",
        "proven",
        "tolerance_px",
        "worst_time_s",
    ),
    "target.boxes[]": ("center_in_object", "size"),
    "certificate": (
        "certified",
        "instants",
        "level",
        "method",
        "min_margin_px",
        "segments",
        "tolerance_px",
    ),
    "certificate.segments[]": ("certified", "failed_bound", "min_margin_px", "segment", "steps"),
    "uncertainty": ("border_px", "displacement_m", "min_depth_m", "reduction_px", "set"),
}


def _reject_unknown(table: Any, where: str) -> None:
    """Raise :class:`PlanFileError` for a key not in :data:`KNOWN_KEYS`, suggesting one."""
    if not isinstance(table, dict):
        raise PlanFileError(
            f"{where or 'plan'}: must be an object",
            received=type(table).__name__,
            expected="object",
        )
    allowed: Iterable[str] = KNOWN_KEYS[where]
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), list(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            path = f"{where}.{key}" if where else str(key)
            raise PlanFileError(
                f"{path}: unknown key{hint}", received=key, expected=sorted(allowed)
            )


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
        joint_order: For ``joint_sequential``: the order the joints move in (0-based;
            stored 1-based in the file), or None for ``1, 2, ..., n``.
        uncertainty: The uncertainty set the plan was certified for, with its recorded
            depth floor as ``min_depth_m``, or None.
        controller: The controller profile the plan was made for (its motion and timing),
            or None.
        scene: The cell (obstacles, floor, collision settings) the plan was made in, or None.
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
    joint_order: tuple[int, ...] | None = None
    uncertainty: ModelUncertainty | None = None
    controller: ControllerProfile | None = None
    scene: Scene | None = None

    def interpolator(self) -> Interpolator:
        """The plan's interpolation as planned: its controller's motion when it has one."""
        if self.controller is not None:
            return self.controller.interpolator(self.interpolation, self.robot, self.joint_order)
        return make_interpolator(self.interpolation, self.robot, self.joint_order)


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


def load_plan_file(path: str | Path, *, urdf: str | Path | None = None) -> PlanDocument:
    """Read and validate a ``visway.plan/1`` file.

    The robot is re-created as it was planned on: the built-in A465, an
    ``example-robot-data`` arm by name (``robot.source``) or the URDF file, with the
    recorded tip frame, camera mount and joint limits (``robot.limits``; files without
    them get the model's). A relative ``robot.urdf`` starts at the plan file's folder; a
    recorded ``robot.urdf_sha256`` (and ``robot.mesh_sha256``) must match the file
    (:mod:`visway.io.urdf_files`).

    Args:
        path: The plan file.
        urdf: The URDF to load instead of the recorded one (it has moved), for plans of
            URDF robots; it must have the recorded SHA-256 when the plan has one.

    Raises:
        PlanFileError: Not a file, not JSON, wrong format tag, missing keys, bad values
            (joint values in degrees ...: :mod:`visway.io.plausibility`), the URDF (or
            ``example-robot-data`` robot) it names is missing, the URDF or a mesh has another
            SHA-256 than recorded, or ``urdf`` is given for a robot that is not loaded from a
            URDF file.
        InputFileError: The file (or its URDF) is too large, not UTF-8, binary,
            unreadable or nested too deeply.
        WorkLimitError: More boxes, waypoints or samples than visway accepts.
    """
    file = Path(path)
    if not file.is_file():
        raise PlanFileError(
            f"plan file not found: {file}",
            received=str(file),
            expected="an existing visway.plan/1 file",
        )
    try:
        raw = parse_json(read_text_file(file, "plan file"), str(file))
    except json.JSONDecodeError as exc:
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
    check_plan_counts(raw, str(file))
    try:
        doc = _parse(raw, file.parent, urdf)
    except (PlanFileError, InputFileError):
        raise
    except VisWayError as exc:
        raise PlanFileError(f"{file}: {exc}", received=exc.received, expected=exc.expected) from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanFileError(
            f"{file}: malformed plan ({exc!r})", received=str(exc), expected=PLAN_FORMAT
        ) from exc
    motions = {"waypoints": doc.waypoints, "samples.q": doc.q}
    check_plan_values(str(file), doc.camera, doc.target, doc.robot, motions)
    return doc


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


def _no_override(urdf: str | Path | None, robot: str) -> None:
    if urdf is not None:
        raise PlanFileError(
            f"--urdf {urdf}: the plan's robot is {robot}, not loaded from a URDF file",
            received=str(urdf),
            expected="no --urdf, or a plan of a URDF robot (robot.source 'urdf')",
        )


def _robot(robot_raw: Any, plan_dir: Path, urdf_override: str | Path | None) -> Robot:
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
        _no_override(urdf_override, "the built-in crs_a465")
        return Robot.a465(mount, **limits)
    if source == "example-robot-data":  # an unknown name raises, listing the known ones
        _no_override(urdf_override, f"the example-robot-data arm {robot_raw.get('name')!r}")
        flange = robot_raw.get("flange_frame")
        tip = None if flange is None else str(flange)
        return Robot.from_name(str(robot_raw.get("name")), tip, mount, **limits)
    urdf = locate_urdf(robot_raw, plan_dir, urdf_override)
    kwargs: dict[str, Any] = dict(limits)
    if isinstance(robot_raw.get("name"), str):
        kwargs["name"] = robot_raw["name"]
    return Robot.from_urdf(urdf, str(robot_raw.get("flange_frame", "flange")), mount, **kwargs)


def _parse(raw: dict[str, Any], plan_dir: Path, urdf: str | Path | None) -> PlanDocument:
    _reject_unknown(raw, "")
    for where in ("robot", "camera", "target", "samples"):
        _reject_unknown(raw[where], where)
    for box in raw["target"]["boxes"]:
        _reject_unknown(box, "target.boxes[]")
    for where in ("margin", "planning", "certificate", "uncertainty"):
        if raw.get(where) is not None:
            _reject_unknown(raw[where], where)
    certificate = raw.get("certificate")
    if certificate is not None:
        if not isinstance(certificate.get("segments"), list):
            raise PlanFileError(
                "certificate.segments: must be a list",
                received=certificate.get("segments"),
                expected="list of objects",
            )
        for entry in certificate["segments"]:
            _reject_unknown(entry, "certificate.segments[]")
    robot = _robot(raw["robot"], plan_dir, urdf)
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
        robot,
        camera,
        target,
        object_in_base,
        interpolation,
        waypoints,
        t,
        q,
        visible,
        raw,
        _joint_order(raw.get("joint_order"), interpolation, robot.dof),
        _uncertainty(raw.get("uncertainty")),
        _profile(raw.get("controller"), robot),
        scene_from_record(raw.get("scene")),
    )


def _uncertainty(value: Any) -> ModelUncertainty | None:
    """The recorded set, its depth floor fixed to the recorded one (checked values)."""
    if value is None:
        return None
    values = value.get("set")
    if not isinstance(values, dict):
        raise PlanFileError(
            "uncertainty.set: must be an object", received=values, expected="object"
        )
    floor = value.get("min_depth_m")
    return ModelUncertainty.from_mapping({**values, "min_depth_m": floor}, "uncertainty.set")


def _profile(value: Any, robot: Robot) -> ControllerProfile | None:
    """The file's controller profile with its speeds filled (older files: none)."""
    profile = read_controller(value)
    return None if profile is None else profile.resolved(robot.limits)


def _joint_order(value: Any, interpolation: str, dof: int) -> tuple[int, ...] | None:
    """The file's 1-based ``joint_order`` as a 0-based tuple (checked)."""
    if value is None:
        return None
    expected = f"a permutation of 1..{dof}"
    order = joint_order_from_file(value, dof) if interpolation == "joint_sequential" else None
    if order is None:
        raise PlanFileError(
            f"joint_order: must be {expected} with joint_sequential, got {value!r}",
            received=value,
            expected=expected,
        )
    return order
