"""Values almost surely in the wrong unit (errors) and plausible but unusual ones (warnings).

Scenario and plan files run these after their own type and range checks. An error names
the key, the value with its unit and the likely mistake (``focal_length_mm = 0.008``:
metres?); a warning is a :class:`visway.errors.UnusualValueWarning` and the work goes on.
The thresholds (:data:`FOCAL_MM`, :data:`FOV_DEG`, :data:`IMAGE_PX`, :data:`ASPECT`,
:data:`FPS_USUAL`, :data:`BOX_M`) are in ``docs/errors.md``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np

from visway._limits import MAX_BOXES, MAX_SAMPLES_PER_MOTION, MAX_WAYPOINTS, check_count
from visway.errors import (
    InvalidInputError,
    PlanFileError,
    ScenarioError,
    UnusualValueWarning,
    WorkLimitError,
)
from visway.kinematics.limits import JointLimits
from visway.kinematics.robot import Robot
from visway.vision.camera import Camera
from visway.vision.target import Target

__all__ = [
    "ASPECT",
    "BOX_M",
    "FOCAL_MM",
    "FOV_DEG",
    "FPS_USUAL",
    "IMAGE_PX",
    "Fail",
    "check_box_size",
    "check_camera",
    "check_focal_length_mm",
    "check_joint_values",
    "check_motion_samples",
    "check_plan_counts",
    "check_plan_values",
    "scenario_fail",
]

#: ``(error below, warn below, warn above, error above)`` for each checked quantity.
#: Lens focal length [mm].
FOCAL_MM = (0.5, 2.0, 300.0, 5000.0)
#: Field of view, horizontal and vertical [deg].
FOV_DEG = (0.01, 1.0, 120.0, 170.0)
#: Image width and height [px] (no lower bounds: the camera checks >= 1).
IMAGE_PX = (20_000, 100_000)
#: Ratio fx / fy (warn above, error above; and their inverses below).
ASPECT = (1.5, 10.0)
#: Frame rates [1/s] outside this range are accepted (0.1 to 10,000) with a warning.
FPS_USUAL = (1.0, 1000.0)
#: Box edge [m].
BOX_M = (1e-4, 1e-3, 3.0, 10.0)

#: Raises the reader's error for a key: ``fail(key, message, received, expected)``.
Fail = Callable[[str, str, Any, Any], NoReturn]


def _fail(key: str, message: str, received: Any, expected: Any) -> NoReturn:
    raise InvalidInputError(f"{key}: {message}", received=received, expected=expected)


def scenario_fail(key: str, message: str, received: Any, expected: Any) -> NoReturn:
    """The :data:`Fail` of scenario files: a :class:`ScenarioError` for the key."""
    raise ScenarioError(message, key=key, received=received, expected=expected)


def _plan_fail(key: str, message: str, received: Any, expected: Any) -> NoReturn:
    raise PlanFileError(f"{key}: {message}", received=received, expected=expected)


def _warn(key: str, message: str) -> None:
    warnings.warn(f"{key}: {message}", UnusualValueWarning, stacklevel=3)


def check_focal_length_mm(value: float, key: str, fail: Fail = _fail) -> None:
    """A lens focal length [mm]: below 0.5 mm it was given in metres, above 5 m in um.

    Args:
        value: The focal length [mm] (already finite and > 0).
        key: Its key, for messages.
        fail: Raises the reader's error.
    """
    lo, low, high, hi = FOCAL_MM
    if value < lo:
        fail(
            key,
            f"{value:g} mm is not a lens focal length: it is in millimetres "
            f"(was {value:g} in metres? that is {value * 1000:g} mm)",
            value,
            f"{lo:g} to {hi:g} mm",
        )
    if value > hi:
        fail(
            key,
            f"{value:g} mm ({value / 1000:g} m) is not a lens focal length: it is in "
            f"millimetres (was it in micrometres? that is {value / 1000:g} mm)",
            value,
            f"{lo:g} to {hi:g} mm",
        )
    if value < low or value > high:
        _warn(key, f"{value:g} mm is an unusual lens focal length (usual: {low:g} to {high:g} mm)")


def check_camera(camera: Camera, key: str, fail: Fail = _fail) -> None:
    """Image size, field of view, pixel aspect and frame rate of a camera.

    An image over 100,000 px wide is not an image; a field of view over 170 deg or under
    0.01 deg means the focal length [px] is in another unit; so do pixels 10 times taller
    than wide. Unusual but possible values warn.

    Args:
        camera: The camera (already valid as a camera).
        key: Its table, for messages (``"camera"``).
        fail: Raises the reader's error.
    """
    warn_px, max_px = IMAGE_PX
    for name in ("width", "height"):
        size = int(getattr(camera, name))
        if size > max_px:
            fail(
                f"{key}.{name}",
                f"{size:,} px is not an image size (at most {max_px:,} px)",
                size,
                f"at most {max_px:,} px",
            )
        if size > warn_px:
            _warn(f"{key}.{name}", f"{size:,} px is an unusually large image")
    lo, low, high, hi = FOV_DEG
    for axis, size, focal, name in (
        ("horizontal", camera.width, camera.fx, "fx"),
        ("vertical", camera.height, camera.fy, "fy"),
    ):
        fov = math.degrees(2.0 * math.atan(size / (2.0 * focal)))
        what = f"{name} = {focal:g} px gives a {fov:.4g} deg {axis} field of view over {size} px"
        if fov > hi or fov < lo:
            fail(
                f"{key}.{name}",
                f"{what}: focal lengths are in pixels (focal length / pixel pitch); "
                "was it in mm or m?",
                focal,
                f"a field of view of {lo:g} to {hi:g} deg",
            )
        if fov > high or fov < low:
            _warn(f"{key}.{name}", f"{what}; usual: {low:g} to {high:g} deg")
    warn_ratio, max_ratio = ASPECT
    ratio = camera.fx / camera.fy
    if max(ratio, 1.0 / ratio) > max_ratio:
        fail(
            f"{key}.fy",
            f"fx / fy = {ratio:.3g}: pixels {max(ratio, 1 / ratio):.3g} times taller than "
            "wide (or wider than tall); are fx and fy in the same unit (px)?",
            (camera.fx, camera.fy),
            f"fx / fy between {1 / max_ratio:g} and {max_ratio:g}",
        )
    if max(ratio, 1.0 / ratio) > warn_ratio:
        _warn(f"{key}.fy", f"fx / fy = {ratio:.3g}: unusually non-square pixels")
    fps_low, fps_high = FPS_USUAL
    if not fps_low <= camera.fps <= fps_high:
        _warn(
            f"{key}.fps",
            f"{camera.fps:g} frames/s is an unusual frame rate (usual: {fps_low:g} to "
            f"{fps_high:g}); every motion is checked at this rate",
        )


def check_box_size(size: Any, key: str, fail: Fail = _fail) -> None:
    """Box edges [m]: over 10 m or under 0.1 mm is a unit mistake; over 3 m or under 1 mm warns.

    Args:
        size: The (3,) edges [m], already finite and > 0.
        key: Its key, for messages.
        fail: Raises the reader's error.
    """
    lo, low, high, hi = BOX_M
    edges = np.asarray(size, dtype=np.float64)
    big, small = float(edges.max()), float(edges.min())
    if big > hi:
        fail(
            key,
            f"a {big:g} m box edge is not a target: box sizes are in metres (was it in mm? "
            f"that is {big / 1000:g} m)",
            edges.tolist(),
            f"edges of {lo * 1000:g} mm to {hi:g} m",
        )
    if small < lo:
        fail(
            key,
            f"a {small * 1000:g} mm box edge is too thin to see: box sizes are in metres "
            f"(at least {lo * 1000:g} mm)",
            edges.tolist(),
            f"edges of {lo * 1000:g} mm to {hi:g} m",
        )
    if big > high or small < low:
        _warn(key, f"box edges {edges.tolist()} m: unusually large or small for a target")


def check_joint_values(
    q: Any, limits: JointLimits, prismatic: Any, key: str, fail: Fail = _fail
) -> None:
    """Joint values [rad, m] far outside the robot's range are in another unit (degrees?).

    A revolute joint more than half a turn (pi rad) beyond its limits, or a prismatic one
    more than its whole travel beyond them, cannot be right: the error names the first
    such value. A value just outside the limits warns (the motion violates the limits).

    Args:
        q: (N, n) joint values [rad, or m for prismatic joints].
        limits: The robot's joint limits.
        prismatic: (n,) which joints are prismatic.
        key: Where the values are (``"waypoints"``).
        fail: Raises the reader's error.
    """
    values = np.asarray(q, dtype=np.float64).reshape(-1, limits.dof)
    slide = np.asarray(prismatic, dtype=bool)
    slack = np.where(slide, limits.upper - limits.lower, math.pi)
    far = (values < limits.lower - slack) | (values > limits.upper + slack)
    if np.any(far):
        row, joint = (int(i) for i in np.argwhere(far)[0])
        value = float(values[row, joint])
        unit = "m" if slide[joint] else "rad"
        lo, hi = float(limits.lower[joint]), float(limits.upper[joint])
        extra = "" if slide[joint] else f" ({math.degrees(value):.4g} deg)"
        hint = "(was it in mm?)" if slide[joint] else "(was it written in degrees?)"
        fail(
            f"{key}[{row}][{joint}]",
            f"joint {joint + 1} at {value:.4g} {unit}{extra} is far outside its range "
            f"[{lo:.3g}, {hi:.3g}] {unit}: plan files hold radians and metres {hint}",
            value,
            f"[{lo:.3g}, {hi:.3g}] {unit}",
        )
    if not limits.within(values, tolerance=1e-6):
        _warn(key, "joint values outside the robot's position limits")


def check_motion_samples(limits: JointLimits, fps: float, key: str) -> float:
    """Refuse a task whose motions could need more than the sample limit at the frame rate.

    The bound is the frame rate times the time to move every joint across its whole range
    one after the other, each at its velocity and acceleration limits (the longest
    joint-space motion the limits allow).

    Args:
        limits: The robot's joint limits.
        fps: The camera frame rate [1/s].
        key: Where the frame rate is, for messages.

    Returns:
        The bound on the samples of one motion.

    Raises:
        WorkLimitError: More than :data:`visway._limits.MAX_SAMPLES_PER_MOTION`.
    """
    span = limits.upper - limits.lower
    v, a = limits.velocity, limits.acceleration
    cruise = span >= v * v / a
    times = np.where(cruise, span / v + v / a, 2.0 * np.sqrt(span / a))
    duration = float(np.sum(times))
    samples = fps * duration
    if samples > MAX_SAMPLES_PER_MOTION:
        raise WorkLimitError(
            f"{key}: a motion may need up to {samples:.3g} samples ({fps:g} frames/s x "
            f"{duration:.3g} s, the joints across their ranges at their velocity limits), "
            f"more than the {MAX_SAMPLES_PER_MOTION:,} visway accepts; check the velocity "
            "and acceleration limits and the frame rate",
            received=samples,
            expected=f"at most {MAX_SAMPLES_PER_MOTION:,} samples per motion",
        )
    return samples


def check_plan_counts(raw: Any, source: str) -> None:
    """Boxes, waypoints and samples of a parsed plan document, counted before any is built.

    Raises:
        WorkLimitError: Over :data:`visway._limits.MAX_BOXES`, ``MAX_WAYPOINTS`` or
            ``MAX_SAMPLES_PER_MOTION``.
    """
    if not isinstance(raw, dict):
        return
    target, samples = raw.get("target"), raw.get("samples")
    counted = (
        ("target.boxes", "boxes", target.get("boxes") if isinstance(target, dict) else None),
        ("waypoints", "waypoints", raw.get("waypoints")),
        ("samples.t", "samples", samples.get("t") if isinstance(samples, dict) else None),
    )
    limits = (MAX_BOXES, MAX_WAYPOINTS, MAX_SAMPLES_PER_MOTION)
    for (key, what, value), limit in zip(counted, limits, strict=True):
        if isinstance(value, list):
            check_count(len(value), limit, what, f"{source}: {key}: ")


def check_plan_values(
    source: str, camera: Camera, target: Target, robot: Robot, motions: dict[str, Any]
) -> None:
    """The camera, box sizes and joint values of a plan file read back (see the checks above).

    Args:
        source: The file, for messages.
        camera: Its camera.
        target: Its target.
        robot: Its robot.
        motions: Joint arrays by key (``{"waypoints": (M, n), "samples.q": (N, n)}``).

    Raises:
        PlanFileError: A value almost surely in the wrong unit (angles in degrees ...).
    """
    check_camera(camera, f"{source}: camera", _plan_fail)
    for i, box in enumerate(target.boxes):
        check_box_size(box.size, f"{source}: target.boxes[{i}].size", _plan_fail)
    prismatic = robot.chain.joint_types == 1
    for key, q in motions.items():
        check_joint_values(q, robot.limits, prismatic, f"{source}: {key}", _plan_fail)
