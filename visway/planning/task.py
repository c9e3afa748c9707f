"""A planning task: robot, camera, target, start joints and the two object views."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np

from visway.errors import InvalidInputError, TargetNotVisibleError
from visway.geometry import as_transform
from visway.kinematics.robot import Robot
from visway.planning.posechain import PoseChain
from visway.trajectory import Interpolator, JointSequentialInterpolator, make_interpolator
from visway.trajectory.profiles import ControllerProfile, profile_interpolation
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.obstacles import Scene
from visway.vision.reference import border_margins
from visway.vision.scene import SceneChecker
from visway.vision.scene_reference import ReferenceScene
from visway.vision.target import Target
from visway.vision.visibility import VisibilityChecker

__all__ = ["Task", "view_margin"]


def view_margin(camera: Camera, target: Target, object_in_camera: FloatArray) -> float:
    """Margin [px] of the target seen with the object at ``object_in_camera`` (4, 4).

    ``-inf`` when a vertex is not in front of the camera.
    """
    pts = target.vertices_in(object_in_camera)
    with np.errstate(divide="ignore", invalid="ignore"):
        pixels = camera.project(pts)
    return float(border_margins(camera, pixels, pts[:, 2]))


@dataclass(frozen=True, eq=False)
class Task:
    """Everything one plan needs. Validated on construction.

    Attributes:
        robot: The robot with its camera mount.
        camera: The camera (intrinsics, fps, forbidden border).
        target: The target's boxes in the object frame.
        q_initial: (n,) start joints [rad], within limits.
        object_in_camera_initial: (4, 4) object pose seen in the initial image, (cHo)_initial.
        object_in_camera_desired: (4, 4) object pose in the reference image, (cHo)_desired.
        interpolation: Name of the controller's interpolation (see
            :data:`visway.trajectory.INTERPOLATION_NAMES`).
        name: A label for reports.
        joint_order: For ``joint_sequential``: the order in which the joints move (0-based
            permutation of ``0..n-1``); ``None`` for ``0, 1, ..., n-1``. Controllers differ.
        controller: A controller profile (``visway.trajectory.profiles``): the motion is
            then the one that controller executes, timed by its law. On construction the
            profile's default speed and acceleration are filled from the joint limits, and
            ``interpolation`` becomes the executed one (``joint_linear`` and ``quintic``
            become ``lspb``, the joint move's trapezoid, on the same path).
        scene: The cell's obstacles, floor and collision settings
            (:class:`visway.vision.obstacles.Scene`); with one, a sample is visible only if
            the target is also unoccluded and the robot collision-free
            (``docs/obstacles.md``). None: field of view only.

    Raises:
        InvalidInputError: Bad shapes, values or interpolation name.
        ControllerError: A controller that cannot execute the interpolation, or a speed
            above the joint limits.
        JointLimitError: ``q_initial`` outside the limits.
        TargetNotVisibleError: The target is not fully visible in the initial or desired view.
        CameraInObstacleError: An obstacle holds the camera at the start.
        ObstacleTargetError: An obstacle meets the target.
    """

    robot: Robot
    camera: Camera
    target: Target
    q_initial: FloatArray = field(repr=False)
    object_in_camera_initial: FloatArray = field(repr=False)
    object_in_camera_desired: FloatArray = field(repr=False)
    interpolation: str = "joint_linear"
    name: str = "task"
    joint_order: tuple[int, ...] | None = None
    controller: ControllerProfile | None = None
    scene: Scene | None = None

    def __post_init__(self) -> None:
        for attr, kind in (("robot", Robot), ("camera", Camera), ("target", Target)):
            value = getattr(self, attr)
            if not isinstance(value, kind):
                raise InvalidInputError(
                    f"task {attr} must be a visway {kind.__name__}, got {type(value).__name__}",
                    received=type(value).__name__,
                    expected=kind.__name__,
                )
        q0 = self.robot.joints(self.q_initial, "q_initial")
        self.robot.limits.require_within(q0, "q_initial")
        q0.setflags(write=False)
        object.__setattr__(self, "q_initial", q0)
        for attr in ("object_in_camera_initial", "object_in_camera_desired"):
            pose = as_transform(getattr(self, attr), attr)
            pose.setflags(write=False)
            object.__setattr__(self, attr, pose)
        if self.joint_order is not None:
            object.__setattr__(self, "joint_order", tuple(self.joint_order))
        if self.controller is not None:
            if not isinstance(self.controller, ControllerProfile):
                raise InvalidInputError(
                    "task controller must be a ControllerProfile, got "
                    f"{type(self.controller).__name__}",
                    received=type(self.controller).__name__,
                    expected="ControllerProfile",
                )
            executed = profile_interpolation(self.interpolation, self.controller.name)
            object.__setattr__(self, "interpolation", executed)
            object.__setattr__(self, "controller", self.controller.resolved(self.robot.limits))
        self.interpolator()  # validates the name and the joint order
        for label, attr in (
            ("initial", "object_in_camera_initial"),
            ("desired", "object_in_camera_desired"),
        ):
            margin = view_margin(self.camera, self.target, getattr(self, attr))
            if not margin >= 0:
                raise TargetNotVisibleError(
                    f"the target is not fully visible in the {label} view: margin "
                    f"{margin:.1f} px (a vertex is outside the image minus the "
                    f"{self.camera.margin_px:g} px border, or behind the camera)",
                    received={"view": label, "margin_px": margin},
                    expected="margin >= 0 px",
                )
        if self.scene is not None:
            if not isinstance(self.scene, Scene):
                raise InvalidInputError(
                    f"task scene must be a visway Scene, got {type(self.scene).__name__}",
                    received=type(self.scene).__name__,
                    expected="Scene",
                )
            checker = self.scene_checker()
            assert checker is not None
            checker.validate_start(self.q_initial)

    def __getstate__(self) -> dict[str, Any]:
        """The fields only, for pickling (the checkers are rebuilt on first use).

        The built checkers hold Pinocchio and coal objects that do not pickle.
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)

    def interpolator(self) -> Interpolator:
        """The controller's interpolation of this task (built once)."""
        return self._interpolator

    @cached_property
    def _interpolator(self) -> Interpolator:
        if self.controller is not None:
            interpolator = self.controller.interpolator(
                self.interpolation, self.robot, self.joint_order
            )
        else:
            interpolator = make_interpolator(self.interpolation, self.robot, self.joint_order)
        if isinstance(interpolator, JointSequentialInterpolator):
            interpolator.order_for(self.robot.dof)  # the order fits the arm
        return interpolator

    def pose_chain(self) -> PoseChain:
        """Eqs. (1)-(5) for this task (computed once)."""
        return self._pose_chain

    def checker(self) -> VisibilityChecker:
        """A visibility checker for this task's target in the base frame (built once)."""
        return self._checker

    @cached_property
    def _pose_chain(self) -> PoseChain:
        return PoseChain.compute(
            self.robot, self.q_initial, self.object_in_camera_initial, self.object_in_camera_desired
        )

    def scene_checker(self) -> SceneChecker | None:
        """Occlusion and collision of the task's cell (built once), None without a scene."""
        return self._scene_checker

    def reference_scene(self) -> ReferenceScene | None:
        """The plain twin of :meth:`scene_checker` (the re-checks use it), None without a scene."""
        return self._reference_scene

    @cached_property
    def _reference_scene(self) -> ReferenceScene | None:
        if self.scene is None:
            return None
        return ReferenceScene(self.robot, self.target, self.pose_chain().object_in_base, self.scene)

    @cached_property
    def _scene_checker(self) -> SceneChecker | None:
        if self.scene is None:
            return None
        return SceneChecker(self.robot, self.target, self.pose_chain().object_in_base, self.scene)

    @cached_property
    def _checker(self) -> VisibilityChecker:
        return VisibilityChecker(
            self.robot,
            self.camera,
            self.target,
            self.pose_chain().object_in_base,
            self.scene_checker(),
        )
