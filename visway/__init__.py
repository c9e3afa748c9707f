"""visway: sparse waypoints that keep the target in view of an eye-in-hand camera.

The public API, in one import::

    from visway import load_scenario, plan

    result = plan(load_scenario("paper_experiment_1").task)
"""

from visway.errors import (
    ConfigurationError,
    FileEncodingError,
    FileTooLargeError,
    InputFileError,
    InterpolationError,
    InvalidInputError,
    InvalidRotationError,
    JointLimitError,
    NestingTooDeepError,
    NotTextFileError,
    NoVisiblePlanError,
    OutputPlaceError,
    PlanFileError,
    PointFileError,
    PoseEstimationError,
    PreviewServerError,
    RobotModelError,
    ScenarioError,
    ShapeError,
    TargetNotVisibleError,
    UnreachablePoseError,
    UnreadableFileError,
    UnusualValueWarning,
    VisWayError,
    VisWayWarning,
    WorkLimitError,
)
from visway.io import (
    CheckResult,
    PlanDocument,
    Scenario,
    check_plan,
    load_plan_file,
    load_scenario,
    write_plan,
)
from visway.kinematics import (
    JointLimits,
    NumericIk,
    Robot,
)
from visway.planning import (
    Candidate,
    IbvsOptions,
    Plan,
    PlannerOptions,
    Task,
    Verification,
    WaypointOptions,
    plan,
)
from visway.trajectory import (
    INTERPOLATION_NAMES,
    Trajectory,
    make_interpolator,
)
from visway.vision import (
    Box,
    Camera,
    Target,
    VisibilityChecker,
    xc_hr70,
)

__version__ = "0.1.0"

__all__ = [
    "INTERPOLATION_NAMES",
    "Box",
    "Camera",
    "Candidate",
    "CheckResult",
    "ConfigurationError",
    "FileEncodingError",
    "FileTooLargeError",
    "IbvsOptions",
    "InputFileError",
    "InterpolationError",
    "InvalidInputError",
    "InvalidRotationError",
    "JointLimitError",
    "JointLimits",
    "NestingTooDeepError",
    "NoVisiblePlanError",
    "NotTextFileError",
    "NumericIk",
    "OutputPlaceError",
    "Plan",
    "PlanDocument",
    "PlanFileError",
    "PlannerOptions",
    "PointFileError",
    "PoseEstimationError",
    "PreviewServerError",
    "Robot",
    "RobotModelError",
    "Scenario",
    "ScenarioError",
    "ShapeError",
    "Target",
    "TargetNotVisibleError",
    "Task",
    "Trajectory",
    "UnreachablePoseError",
    "UnreadableFileError",
    "UnusualValueWarning",
    "Verification",
    "VisWayError",
    "VisWayWarning",
    "VisibilityChecker",
    "WaypointOptions",
    "WorkLimitError",
    "__version__",
    "check_plan",
    "load_plan_file",
    "load_scenario",
    "make_interpolator",
    "plan",
    "write_plan",
    "xc_hr70",
]
