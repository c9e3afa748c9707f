"""Scenario files (TOML): a task described in a file, validated with errors naming the key.

Layout (all angles in degrees at this edge, lengths in metres)::

    name = "paper-experiment-1"
    [robot]
    builtin = "crs_a465"              # or: urdf = "path.urdf", flange_frame = "flange"
    initial_joints_deg = [0, 10, 80, 0, 90, 0]
    camera_in_flange = { translation_m = [0, 0.06, 0.04], rpy_deg = [0, 0, 0] }
    [camera]
    preset = "xc_hr70"                # with focal_length_mm; or width, height, fx, fy, cx, cy
    focal_length_mm = 8.0
    margin_px = 10
    fps = 30
    [target]
    object_in_camera_initial = { translation_m = [...], rpy_deg = [...] }
    object_in_camera_desired = { translation_m = [...], rpy_deg = [...] }
    [[target.boxes]]
    size_m = [0.2, 0.2, 0.2]
    center_in_object = { translation_m = [0, 0, 0] }
    [planner]
    interpolation = "joint_linear"
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from visway.camera import Camera, xc_hr70
from visway.errors import ScenarioError, VisWayError
from visway.io._fields import Fields
from visway.planning.task import Task
from visway.robot import Robot
from visway.target import Box, Target
from visway.trajectory import INTERPOLATION_NAMES

__all__ = ["BUILTIN_SCENARIOS", "Scenario", "builtin_scenario", "load_scenario", "parse_scenario"]

BUILTIN_ROBOTS = ("crs_a465",)
CAMERA_PRESETS = ("xc_hr70",)
#: Scenario files shipped with visway (``visway plan NAME`` accepts these names).
BUILTIN_SCENARIOS = ("paper_experiment_1", "paper_experiment_2")


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file.

    Attributes:
        task: The validated task.
        source: Where it was read from.
        description: Free text from the file.
    """

    task: Task
    source: str
    description: str = ""


def _robot(fields: Fields, base_dir: Path) -> tuple[Robot, np.ndarray]:
    mount = fields.optional_pose("camera_in_flange")
    if fields.has("builtin"):
        fields.string("builtin", choices=BUILTIN_ROBOTS)
        robot = Robot.a465(mount)
    else:
        urdf = fields.string("urdf")
        flange = fields.string("flange_frame", "flange")
        path = Path(urdf) if Path(urdf).is_absolute() else base_dir / urdf
        try:
            robot = Robot.from_urdf(path, flange, mount)
        except VisWayError as exc:
            raise ScenarioError(
                str(exc), key=fields.key("urdf"), received=urdf, expected="a loadable URDF"
            ) from exc
    q0 = np.radians(fields.vector("initial_joints_deg", robot.dof))
    fields.done()
    return robot, q0


def _camera(fields: Fields) -> Camera:
    margin = fields.number("margin_px", 10.0, minimum=0.0)
    fps = fields.number("fps", 30.0, exclusive_minimum=0.0)
    try:
        if fields.has("preset"):
            fields.string("preset", choices=CAMERA_PRESETS)
            focal = fields.number("focal_length_mm", exclusive_minimum=0.0)
            camera = xc_hr70(focal, fps=fps, margin_px=margin)
        else:
            camera = Camera(
                width=fields.integer("width"),
                height=fields.integer("height"),
                fx=fields.number("fx", exclusive_minimum=0.0),
                fy=fields.number("fy", exclusive_minimum=0.0),
                cx=fields.number("cx"),
                cy=fields.number("cy"),
                fps=fps,
                margin_px=margin,
            )
    except ScenarioError:
        raise
    except VisWayError as exc:
        raise ScenarioError(
            str(exc), key=fields.path, received=exc.received, expected=exc.expected
        ) from exc
    fields.done()
    return camera


def _target(fields: Fields) -> tuple[Target, np.ndarray, np.ndarray]:
    initial = fields.pose("object_in_camera_initial")
    desired = fields.pose("object_in_camera_desired")
    raw = fields.raw("boxes")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(
            "must be a non-empty array of tables ([[target.boxes]])",
            key=fields.key("boxes"),
            received=raw,
            expected="array of tables",
        )
    boxes = []
    for i, item in enumerate(raw):
        box = Fields(item, f"{fields.key('boxes')}[{i}]")
        size = box.vector("size_m", 3)
        if np.any(size <= 0):
            raise ScenarioError(
                f"box sizes must be > 0, got {size.tolist()}",
                key=box.key("size_m"),
                received=size.tolist(),
                expected="positive lengths [m]",
            )
        center = box.optional_pose("center_in_object")
        box.done()
        boxes.append(Box(size, np.eye(4) if center is None else center))
    fields.done()
    return Target(tuple(boxes)), initial, desired


def parse_scenario(
    document: Any, base_dir: Path | None = None, source: str = "<memory>"
) -> Scenario:
    """Build a scenario from a parsed TOML document.

    Args:
        document: The parsed mapping.
        base_dir: Directory relative URDF paths are resolved against.
        source: Label for messages.

    Returns:
        The scenario with a validated task.

    Raises:
        ScenarioError: A key is missing, unknown, of the wrong type or out of range.
        VisWayError: The task itself is invalid (e.g. target not visible at the start).
    """
    base_dir = base_dir or Path.cwd()
    root = Fields(document, "")
    name = root.string("name", "scenario")
    description = root.string("description", "")
    robot_fields = root.table("robot")
    camera_fields = root.table("camera")
    target_fields = root.table("target")
    planner_fields = root.optional_table("planner")
    robot, q0 = _robot(robot_fields, base_dir)
    camera = _camera(camera_fields)
    target, initial, desired = _target(target_fields)
    interpolation = "joint_linear"
    if planner_fields is not None:
        interpolation = planner_fields.string(
            "interpolation", "joint_linear", choices=INTERPOLATION_NAMES
        )
        planner_fields.done()
    root.done()
    task = Task(robot, camera, target, q0, initial, desired, interpolation, name)
    return Scenario(task, source, description)


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file, or a built-in one by name (:data:`BUILTIN_SCENARIOS`).

    Raises:
        ScenarioError: The file is missing, not TOML, or invalid.
    """
    text: str
    if str(path) in BUILTIN_SCENARIOS:
        text = resources.files("visway.data").joinpath(f"{path}.toml").read_text()
        base = Path.cwd()
    else:
        file = Path(path)
        if not file.is_file():
            raise ScenarioError(
                "scenario file not found",
                key=str(path),
                received=str(path),
                expected=f"a TOML file or one of {', '.join(BUILTIN_SCENARIOS)}",
            )
        text = file.read_text()
        base = file.resolve().parent
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(
            f"not valid TOML: {exc}", key=str(path), received=str(path), expected="TOML"
        ) from exc
    return parse_scenario(document, base, str(path))


def builtin_scenario(name: str) -> Scenario:
    """A built-in scenario by name."""
    return load_scenario(name)
