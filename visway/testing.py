"""Helpers for tests, benchmarks, scripts and examples: example and random tasks.

Nothing in the library imports this module. Every helper is deterministic for its inputs
(``random_task`` draws from the generator it is given).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from visway.geometry import inverse
from visway.io.plan_file import write_plan
from visway.kinematics.robot import Robot
from visway.planning.certificate import certificate_from
from visway.planning.motion_check import motion_margin
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.trajectory import make_interpolator
from visway.typing import FloatArray
from visway.vision.camera import xc_hr70
from visway.vision.target import Box, Target
from visway.vision.visibility import VisibilityChecker

__all__ = [
    "SegmentCheck",
    "check_random_segment",
    "look_at",
    "make_plan_file",
    "make_task",
    "named_robot",
    "random_corner_checker",
    "random_segment_checker",
    "random_task",
    "recheck",
    "task_to_toml",
]


@cache
def named_robot(name: str) -> Robot:
    """The A465 (``"a465"``) or an example-robot-data arm by name, built once per process."""
    return Robot.a465() if name == "a465" else Robot.from_name(name)


def look_at(
    camera_position: ArrayLike,
    target: ArrayLike,
    roll_deg: float = 0.0,
    up: ArrayLike = (0.0, 0.0, 1.0),
) -> FloatArray:
    """Camera pose (4, 4) at ``camera_position`` [m] with its z axis towards ``target`` [m].

    Args:
        camera_position: (3,) camera centre in the base frame [m].
        target: (3,) point the optical axis passes through [m].
        roll_deg: Rotation about the optical axis [deg].
        up: (3,) direction the image's -y axis leans towards.

    Returns:
        ``camera_in_base`` (4, 4), OpenCV camera axes.
    """
    z = np.asarray(target, float) - np.asarray(camera_position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(np.radians(roll_deg)), np.sin(np.radians(roll_deg))
    rot = np.stack([x, y, z], 1) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = camera_position
    return out


def make_task(
    q_initial_deg: Sequence[float] = (0, 30, 60, 0, 90, 0),
    distance: float = 0.6,
    offset: Sequence[float] = (-0.25, 0.4, 0.4),
    roll_deg: float = 40.0,
    focal_mm: float = 6.0,
    interpolation: str = "joint_linear",
    robot: Robot | None = None,
) -> Task:
    """A task whose object sits on the initial optical axis and whose goal orbits it.

    The A465 by default; with the defaults, every direct candidate loses the 20 cm cube
    and virtual IBVS places waypoints.

    Args:
        q_initial_deg: (n,) start joints [deg].
        distance: Object distance along the initial optical axis [m].
        offset: (3,) desired camera position relative to the object, base frame [m].
        roll_deg: Desired camera roll about its optical axis [deg].
        focal_mm: Lens of the XC-HR70 camera [mm].
        interpolation: Interpolation name.
        robot: The robot (default the A465).

    Returns:
        The task, named ``"hand"``.
    """
    robot = robot or Robot.a465()
    q0 = np.radians(np.asarray(q_initial_deg, dtype=np.float64))
    camera_in_base = robot.camera_pose(q0)
    object_in_base = np.eye(4)
    object_in_base[:3, 3] = camera_in_base[:3, 3] + camera_in_base[:3, 2] * distance
    initial = inverse(camera_in_base) @ object_in_base
    desired_camera = look_at(
        object_in_base[:3, 3] + np.asarray(offset), object_in_base[:3, 3], roll_deg
    )
    desired = inverse(desired_camera) @ object_in_base
    return Task(
        robot, xc_hr70(focal_mm), Target.cube(0.2), q0, initial, desired, interpolation, "hand"
    )


def random_task(rng: np.random.Generator, robot: Robot, interpolations: Iterable[str]) -> Task:
    """A random reachable task (the property tests and ``scripts/random_tasks.py``).

    Random start joints; the goal camera stands where a random joint offset of the first
    three joints puts it, aimed at the object (on the initial optical axis, 0.4-0.7 m away)
    with a random roll; a random box (5-25 cm); a 3.5-8 mm lens; an interpolation drawn
    from ``interpolations``.
    """
    q0 = np.radians(
        [
            rng.uniform(-60, 60),
            rng.uniform(0, 50),
            rng.uniform(30, 100),
            rng.uniform(-60, 60),
            rng.uniform(40, 100),
            rng.uniform(-90, 90),
        ]
    )
    delta = np.radians(np.concatenate([rng.uniform(-70, 70, 3), np.zeros(3)]))
    q_goal = np.clip(q0 + delta, robot.limits.lower, robot.limits.upper)
    camera0 = robot.camera_pose(q0)
    object_in_base = np.eye(4)
    object_in_base[:3, 3] = camera0[:3, 3] + camera0[:3, 2] * rng.uniform(0.4, 0.7)
    desired_camera = look_at(
        robot.camera_pose(q_goal)[:3, 3], object_in_base[:3, 3], rng.uniform(-90, 90)
    )
    size = rng.uniform(0.05, 0.25)
    target = Target((Box(np.array([size, size * rng.uniform(0.5, 1.5), size])),))
    return Task(
        robot,
        xc_hr70(rng.uniform(3.5, 8.0)),
        target,
        q0,
        inverse(camera0) @ object_in_base,
        inverse(desired_camera) @ object_in_base,
        str(rng.choice(list(interpolations))),
        "random",
    )


def recheck(task: Task, waypoints: FloatArray, factor: float = 10.0) -> bool:
    """The independent re-check of a motion: reference FK and projection at ``factor`` x fps.

    Args:
        task: The task (robot, camera, target, interpolation).
        waypoints: (M, n) joints [rad].
        factor: Multiple of the frame rate.
    """
    check = verify_motion(
        task.robot,
        task.camera,
        task.checker().points_in_base,
        task.interpolator(),
        np.asarray(waypoints, dtype=np.float64),
        factor,
    )
    return bool(check.passed)


def make_plan_file(path: str | Path) -> Path:
    """Plan :func:`make_task` and write its ``plan.json`` to ``path`` (overwritten)."""
    task = make_task()
    return write_plan(path, plan(task), task, force=True)


def task_to_toml(task: Task, comment: str = "") -> str:
    """A scenario file (TOML text) that :func:`visway.io.load_scenario` reads back as ``task``.

    Only A465 tasks (``builtin = "crs_a465"``) with its default limits; poses as matrices,
    joints in degrees, the camera by its intrinsics. Used to freeze random tasks as test
    scenarios.

    Args:
        task: The task.
        comment: Lines written as ``#`` comments at the top.
    """

    def mat(m: FloatArray) -> str:
        rows = ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in m)
        return "{ matrix = [" + rows + "] }"

    cam = task.camera
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [
        f"name = {task.name!r}".replace("'", '"'),
        "[robot]",
        'builtin = "crs_a465"',
        "initial_joints_deg = ["
        + ", ".join(repr(float(x)) for x in np.degrees(task.q_initial))
        + "]",
        f"camera_in_flange = {mat(task.robot.camera_in_flange)}",
        "[camera]",
        f"width = {cam.width}",
        f"height = {cam.height}",
        f"fx = {cam.fx!r}",
        f"fy = {cam.fy!r}",
        f"cx = {cam.cx!r}",
        f"cy = {cam.cy!r}",
        f"margin_px = {cam.margin_px!r}",
        f"fps = {cam.fps!r}",
        "[target]",
        f"object_in_camera_initial = {mat(task.object_in_camera_initial)}",
        f"object_in_camera_desired = {mat(task.object_in_camera_desired)}",
    ]
    for box in task.target.boxes:
        lines += [
            "[[target.boxes]]",
            "size_m = [" + ", ".join(repr(float(x)) for x in box.size) + "]",
            f"center_in_object = {mat(box.center_in_object)}",
        ]
    lines += ["[planner]", f'interpolation = "{task.interpolation}"']
    return "\n".join(lines) + "\n"


class SegmentCheck(NamedTuple):
    """One random segment: its certificate against a dense check (:func:`check_random_segment`).

    Attributes:
        interpolation: The interpolation of the segment.
        certified: The certificate certifies the segment.
        certified_margin_px: The certificate's worst margin [px].
        dense_min_px: Smallest margin [px] at the dense instants.
        rate_ratio: Largest measured fall of the margin from either end over the bound's
            fall from that end, over the segment as one interval (<= 1 when the bound holds;
            nan when neither falls).
    """

    interpolation: str
    certified: bool
    certified_margin_px: float
    dense_min_px: float
    rate_ratio: float


def random_segment_checker(
    rng: np.random.Generator, robot: Robot, spread: float = 0.25
) -> tuple[Any, FloatArray]:
    """A random checker (a box 0.3-0.9 m in front of the camera, 3.5-12 mm lens) and segment.

    Args:
        rng: The random generator.
        robot: The arm.
        spread: The largest offset per joint [rad].

    Returns:
        The :class:`~visway.vision.visibility.VisibilityChecker` and (2, n) joints: a random
        start and a random offset of up to 0.001-``spread`` rad per joint, within the limits.
    """
    lo, hi = robot.limits.lower, robot.limits.upper
    q0 = rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))
    scale = rng.uniform(0.001, spread)
    q1 = np.clip(q0 + rng.uniform(-scale, scale, robot.dof), lo, hi)
    cam = robot.camera_pose(q0)
    obj = np.eye(4)
    obj[:3, 3] = cam[:3, 3] + cam[:3, 2] * rng.uniform(0.3, 0.9)
    target = Target((Box(rng.uniform(0.05, 0.25, 3)),))
    checker = VisibilityChecker(robot, xc_hr70(rng.uniform(3.5, 12.0)), target, obj)
    return checker, np.stack([q0, q1])


def random_corner_checker(
    rng: np.random.Generator, robot: Robot, spread: float = 0.25
) -> tuple[VisibilityChecker, FloatArray]:
    """A random corner: a box 0.4-0.9 m in front of the camera at a random waypoint.

    Returns:
        The checker (a 5-20 cm box, 3.5-8 mm lens) and (3, n) joints: a random waypoint
        (within 2 rad, 0.3 rad inside the limits) between two random neighbours up to
        ``spread`` [rad] per joint away (clipped to the limits).
    """
    lo, hi = robot.limits.lower, robot.limits.upper
    w = rng.uniform(np.maximum(lo, -2.0) + 0.3, np.minimum(hi, 2.0) - 0.3)
    cam = robot.camera_pose(w)
    obj = np.eye(4)
    obj[:3, 3] = cam[:3, 3] + cam[:3, 2] * rng.uniform(0.4, 0.9)
    target = Target((Box(rng.uniform(0.05, 0.2, 3)),))
    checker = VisibilityChecker(robot, xc_hr70(rng.uniform(3.5, 8.0)), target, obj)
    n = robot.dof
    wp = np.stack([w + rng.uniform(-spread, spread, n), w, w + rng.uniform(-spread, spread, n)])
    return checker, np.clip(wp, lo, hi)


def check_random_segment(
    rng: np.random.Generator,
    robot: Robot,
    interpolation: str,
    dense: int = 1000,
    spread: float = 0.25,
) -> SegmentCheck:
    """Certify one random segment (:func:`random_segment_checker`) and check it densely.

    ``dense`` evenly spaced instants; ``spread`` the largest offset per joint [rad].
    """
    checker, wp = random_segment_checker(rng, robot, spread)
    interp = make_interpolator(interpolation, robot)
    margin = motion_margin(checker, interp, wp, robot.limits, checker.camera.fps)
    cert = certificate_from(margin)
    duration = float(interp.sample(wp, robot.limits, checker.camera.fps).t[-1])
    q = interp.position(wp, robot.limits, np.linspace(0.0, duration, dense))
    margins = checker.margins(q)
    ends = checker.margin_geometry(wp)
    low = checker.margin_lower(ends, wp)[0] if interpolation == "joint_linear" else None
    ratio = math.nan
    if low is not None and np.all(np.isfinite(ends[:, 0])) and np.all(np.isfinite(low)):
        falls = ends[:, 0] - float(margins.min())
        bounds = ends[:, 0] - low
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(bounds > 1e-12, falls / bounds, np.nan)
        if np.any(np.isfinite(ratios)):
            ratio = float(np.nanmax(ratios))
    return SegmentCheck(
        interpolation, cert.certified, cert.min_margin_px, float(margins.min()), ratio
    )
