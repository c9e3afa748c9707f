"""visway: sparse waypoints that keep the target in view of an eye-in-hand camera."""

from visway.errors import (
    ConfigurationError,
    InterpolationError,
    InvalidInputError,
    InvalidRotationError,
    JointLimitError,
    NoVisiblePlanError,
    PlanFileError,
    RobotModelError,
    ScenarioError,
    ShapeError,
    TargetNotVisibleError,
    UnreachablePoseError,
    VisWayError,
)
from visway.kinematics.limits import JointLimits
from visway.kinematics.robot import Robot
from visway.vision.camera import Camera, xc_hr70
from visway.vision.target import Box, Target

__version__ = "0.1.0"

__all__ = [
    "Box",
    "Camera",
    "ConfigurationError",
    "InterpolationError",
    "InvalidInputError",
    "InvalidRotationError",
    "JointLimitError",
    "JointLimits",
    "NoVisiblePlanError",
    "PlanFileError",
    "Robot",
    "RobotModelError",
    "ScenarioError",
    "ShapeError",
    "Target",
    "TargetNotVisibleError",
    "UnreachablePoseError",
    "VisWayError",
    "__version__",
    "xc_hr70",
]
