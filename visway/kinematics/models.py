"""Robots by name (``example-robot-data``) and the arm chain of any Pinocchio model.

:func:`arm_model` turns a Pinocchio model into the serial chain visway plans on: the
joints on the path from the base to the tip frame, each with one angle (or length).
Joints off that path (gripper fingers, a head, the other arm) are locked at the neutral
configuration with ``pinocchio.buildReducedModel``, and continuous joints (``nq = 2``,
stored as cos/sin) become revolute joints with an angle, limited to ``[-pi, pi]``
(:data:`CONTINUOUS_LIMITS`) unless the caller gives other limits. A model that already is
such a chain is returned unchanged (the same object).

:meth:`visway.kinematics.robot.Robot.from_name` loads one of the serial arms shipped
with ``example-robot-data`` (:data:`ROBOT_NAMES`) from its URDF, with a default tip frame per robot.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from visway._files import read_text_file
from visway.errors import RobotModelError
from visway.geometry import as_vector
from visway.kinematics.limits import JointLimits

__all__ = [
    "CONTINUOUS_LIMITS",
    "KNOWN_ROBOTS",
    "ROBOT_NAMES",
    "NamedRobot",
    "arm_model",
    "frame_id",
    "model_limits",
    "prismatic_joints",
    "read_urdf",
    "robot_urdf",
]

#: Position limits [rad] given to a continuous joint (it has none in the URDF).
CONTINUOUS_LIMITS = (-math.pi, math.pi)

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_CONTINUOUS = {
    "JointModelRUBX": "JointModelRX",
    "JointModelRUBY": "JointModelRY",
    "JointModelRUBZ": "JointModelRZ",
    "JointModelRevoluteUnboundedUnaligned": "JointModelRevoluteUnaligned",
}
#: Joint-space vectors (size nv) copied as they are when continuous joints are converted.
_NV_FIELDS = (
    "effortLimit",
    "lowerEffortLimit",
    "upperEffortLimit",
    "velocityLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "lowerDryFrictionLimit",
    "upperDryFrictionLimit",
    "armature",
    "damping",
    "friction",
    "rotorInertia",
    "rotorGearRatio",
)


@dataclass(frozen=True)
class NamedRobot:
    """A serial arm of ``example-robot-data``.

    Attributes:
        loader: Name of the loader class in ``example_robot_data.robots_loader``.
        tip_frame: Default tip (flange) frame.
        note: What the user should know (e.g. limits to give).
    """

    loader: str
    tip_frame: str
    note: str = ""


_NEEDS_VELOCITY = "its URDF gives no velocity limit for joints 1, 4 and 6: give limits"

#: Serial arms of ``example-robot-data`` that
#: :func:`visway.kinematics.robot.load_robot` knows, by name.
KNOWN_ROBOTS: dict[str, NamedRobot] = {
    "bravo7_no_ee": NamedRobot("Bravo7NoEndEffectorLoader", "contact_point", _NEEDS_VELOCITY),
    "kinova": NamedRobot("KinovaLoader", "j2s6s200_end_effector", "continuous joints 1, 4, 6"),
    "panda": NamedRobot("PandaLoader", "panda_link8", "7 DoF; fingers locked"),
    "so101": NamedRobot("SO101Loader", "gripper_frame_link", "5 DoF; jaw locked"),
    "talos_arm": NamedRobot("TalosArmLoader", "arm_left_7_link", "6 DoF; gripper locked"),
    "ur10": NamedRobot("UR10Loader", "tool0"),
    "ur10_limited": NamedRobot("UR10LimitedLoader", "tool0"),
    "ur3": NamedRobot("UR3Loader", "tool0"),
    "ur3_limited": NamedRobot("UR3LimitedLoader", "tool0"),
    "ur5": NamedRobot("UR5Loader", "tool0"),
    "ur5_gripper": NamedRobot("UR5GripperLoader", "tool0"),
    "ur5_limited": NamedRobot("UR5LimitedLoader", "tool0"),
    "xarm7": NamedRobot("xArm7Loader", "link_eef", "7 DoF"),
    "z1": NamedRobot("Z1Loader", "link06", "gripper locked"),
}

#: Names :func:`visway.kinematics.robot.load_robot` accepts, sorted.
ROBOT_NAMES: tuple[str, ...] = tuple(sorted(KNOWN_ROBOTS))


def _frames(model: pin.Model) -> list[str]:
    return sorted({str(f.name) for f in model.frames})


def frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame ``name``; a body frame wins over a joint frame of the same name.

    Raises:
        RobotModelError: No frame has that name (the message lists those that do).
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        names = _frames(model)
        raise RobotModelError(
            f"frame '{name}' is not in the model; frames: {', '.join(names)}",
            received=name,
            expected=names,
        )
    rank = {pin.FrameType.BODY: 0, pin.FrameType.OP_FRAME: 1}
    return min(matches, key=lambda i: (rank.get(model.frames[i].type, 2), i))


def read_urdf(path: str | Path) -> pin.Model:
    """The Pinocchio model of a URDF file (kinematics only, no meshes).

    The file is read with :func:`visway._files.read_text_file` (size limit, UTF-8) and
    parsed from that text.

    Raises:
        RobotModelError: The file is missing or does not parse.
        InputFileError: The file is too large, not UTF-8, binary or unreadable.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(
            f"URDF file not found: {path}", received=str(path), expected="an existing file"
        )
    text = read_text_file(path, "URDF file")
    try:
        return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(
            f"URDF {path} does not parse: {exc}", received=str(path), expected="valid URDF"
        ) from exc


def prismatic_joints(model: pin.Model) -> NDArray[np.bool_]:
    """Which joints (n,) of an arm model (:func:`arm_model`) are prismatic."""
    return np.array([model.joints[j].shortname() in _PRISMATIC for j in range(1, model.njoints)])


def arm_model(model: pin.Model, tip_frame: str) -> pin.Model:
    """The serial chain from the base to ``tip_frame``, one coordinate per joint.

    Args:
        model: Any fixed-base Pinocchio model (a tree is fine).
        tip_frame: The frame the chain ends at (the flange).

    Returns:
        ``model`` itself when it already is a chain of 1-DoF revolute or prismatic joints
        ending at the tip frame's joint; otherwise a new model with the joints off the
        tip's path locked at ``pinocchio.neutral`` and continuous joints made revolute
        (limits :data:`CONTINUOUS_LIMITS`).

    Raises:
        RobotModelError: The frame does not exist (the message lists those that do), is
            fixed to the base, or a joint on its path is not revolute, continuous or
            prismatic (the chain is not serial: free-flyer, spherical, planar ...).
    """
    tip_joint = int(model.frames[frame_id(model, tip_frame)].parentJoint)
    path = [int(j) for j in model.supports[tip_joint]][1:]
    if not path:
        raise RobotModelError(
            f"frame '{tip_frame}' is fixed to the base: no joint moves it",
            received=tip_frame,
            expected="a frame behind at least one joint",
        )
    for jid in path:
        short = model.joints[jid].shortname()
        if short not in _REVOLUTE | _PRISMATIC | set(_CONTINUOUS):
            raise RobotModelError(
                f"the chain to '{tip_frame}' is not serial: joint '{model.names[jid]}' is "
                f"{short.removeprefix('JointModel')} with {model.joints[jid].nv} DoF",
                received={"joint": str(model.names[jid]), "type": short},
                expected="revolute, continuous or prismatic joints (one DoF each)",
            )
    on_path = set(path)
    locked = [j for j in range(1, model.njoints) if j not in on_path]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    if any(model.joints[j].shortname() in _CONTINUOUS for j in range(1, model.njoints)):
        model = _angle_model(model)
    return model


def model_limits(
    model: pin.Model,
    lower: Any = None,
    upper: Any = None,
    velocity: Any = None,
    acceleration: Any = None,
    acceleration_factor: float = 5.0,
) -> JointLimits:
    """Joint limits of an arm model (:func:`arm_model`), each overridable.

    Args:
        model: The arm model (one coordinate per joint).
        lower: Lower position limits (n,) [rad or m]; default the model's.
        upper: Upper position limits (n,) [rad or m]; default the model's.
        velocity: Velocity limits (n,) [rad/s or m/s]; default the model's.
        acceleration: Acceleration limits (n,) [rad/s^2 or m/s^2]; default
            ``acceleration_factor`` times the velocity limits.
        acceleration_factor: See ``acceleration`` [1/s].

    Raises:
        RobotModelError: A joint has no finite position range or no positive velocity
            limit in the model and none was given (the message names the joints).
    """
    n = int(model.nq)
    lo = np.array(model.lowerPositionLimit if lower is None else as_vector(lower, n, "lower"))
    hi = np.array(model.upperPositionLimit if upper is None else as_vector(upper, n, "upper"))
    vel = np.array(model.velocityLimit if velocity is None else as_vector(velocity, n, "velocity"))
    missing = [
        f"{model.names[i + 1]} ({kind})"
        for i in range(n)
        for kind, bad in (
            ("position", not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and hi[i] > lo[i])),
            ("velocity", not (np.isfinite(vel[i]) and vel[i] > 0)),
        )
        if bad
    ]
    if missing:
        raise RobotModelError(
            f"joints without limits in the model: {', '.join(missing)}; give limits explicitly",
            received=missing,
            expected="finite limits for every joint",
        )
    acc = (
        acceleration_factor * vel
        if acceleration is None
        else as_vector(acceleration, n, "acceleration")
    )
    return JointLimits(lo, hi, vel, acc)


def _angle_joint(joint: Any) -> Any:
    """The revolute twin of a continuous joint model (same axis)."""
    short = joint.shortname()
    target = _CONTINUOUS[short]
    if target == "JointModelRevoluteUnaligned":
        data = joint.createData()  # the axis is the angular part of the motion subspace
        joint.calc(data, np.array([1.0, 0.0]))
        return pin.JointModelRevoluteUnaligned(np.asarray(data.S).reshape(6)[3:].copy())
    return getattr(pin, target)()


def _angle_model(model: pin.Model) -> pin.Model:
    """A copy of a serial ``model`` whose continuous joints are revolute (angle coordinate)."""
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    lower: list[float] = []
    upper: list[float] = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        continuous = joint.shortname() in _CONTINUOUS
        new = _angle_joint(joint) if continuous else joint
        idx = out.addJoint(
            int(model.parents[jid]), new, model.jointPlacements[jid], str(model.names[jid])
        )
        out.appendBodyToJoint(idx, model.inertias[jid], pin.SE3.Identity())
        if continuous:
            lower.append(CONTINUOUS_LIMITS[0])
            upper.append(CONTINUOUS_LIMITS[1])
        else:
            lower.append(float(model.lowerPositionLimit[joint.idx_q]))
            upper.append(float(model.upperPositionLimit[joint.idx_q]))
    for frame in list(model.frames)[1:]:
        out.addFrame(pin.Frame(frame), False)
    out.lowerPositionLimit = np.array(lower)
    out.upperPositionLimit = np.array(upper)
    for name in _NV_FIELDS:
        if hasattr(model, name):
            setattr(out, name, np.array(getattr(model, name), dtype=np.float64))
    return out


def _loader(name: str) -> Any:
    if name not in KNOWN_ROBOTS:
        close = difflib.get_close_matches(str(name), ROBOT_NAMES, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise RobotModelError(
            f"unknown robot '{name}'{hint}; known robots: {', '.join(ROBOT_NAMES)}",
            received=name,
            expected=list(ROBOT_NAMES),
        )
    try:
        from example_robot_data import robots_loader
    except ImportError as exc:
        raise RobotModelError(
            f"robot '{name}' needs the example-robot-data package: pip install 'visway[robots]'",
            received=name,
            expected="example-robot-data installed",
        ) from exc
    loader = getattr(robots_loader, KNOWN_ROBOTS[name].loader, None)
    if loader is None:
        raise RobotModelError(
            f"this example-robot-data has no {KNOWN_ROBOTS[name].loader} for robot '{name}'",
            received=name,
            expected="example-robot-data-loaders >= 5",
        )
    return loader


def robot_urdf(name: str) -> Path:
    """The URDF file of a known robot (:data:`ROBOT_NAMES`).

    Raises:
        RobotModelError: Unknown name (the message lists the known ones), or
            ``example-robot-data`` is not installed or lacks the file.
    """
    cls = _loader(name)
    subpath = f"{cls.path}/{cls.urdf_subpath}/{cls.urdf_filename}"
    from example_robot_data.robots_loader import getModelPath

    try:
        root = getModelPath(subpath)
    except OSError as exc:
        raise RobotModelError(
            f"example-robot-data has no {subpath}",
            received=name,
            expected="an installed model",
        ) from exc
    return Path(root) / subpath
