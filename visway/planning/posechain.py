"""The pose chain of the paper (eqs. 1-5): object in base, desired flange pose.

Names: ``flange_in_base`` is rHe, ``camera_in_flange`` eHc, ``object_in_camera`` cHo and
``object_in_base`` rHo.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from visway.geometry import as_transform, inverse
from visway.kinematics.robot import Robot
from visway.typing import FloatArray

__all__ = ["PoseChain", "desired_flange_pose", "object_in_base"]


def object_in_base(
    flange_in_base_initial: Any, camera_in_flange: Any, object_in_camera_initial: Any
) -> FloatArray:
    """Eq. (1): ``rHo = rHe(q_initial) eHc (cHo)_initial``, (4, 4)."""
    out: FloatArray = (
        as_transform(flange_in_base_initial, "flange_in_base_initial")
        @ as_transform(camera_in_flange, "camera_in_flange")
        @ as_transform(object_in_camera_initial, "object_in_camera_initial")
    )
    return out


def desired_flange_pose(
    object_in_base_: Any, camera_in_flange: Any, object_in_camera_desired: Any
) -> FloatArray:
    """Eqs. (2, 5): ``(rHe)_desired = rHo (cHo)_desired^-1 eHc^-1``, (4, 4)."""
    out: FloatArray = (
        as_transform(object_in_base_, "object_in_base")
        @ inverse(as_transform(object_in_camera_desired, "object_in_camera_desired"))
        @ inverse(as_transform(camera_in_flange, "camera_in_flange"))
    )
    return out


@dataclass(frozen=True, eq=False)
class PoseChain:
    """Result of the pose chain for one task.

    Attributes:
        object_in_base: (4, 4) rHo.
        flange_in_base_initial: (4, 4) rHe at the initial joints.
        flange_in_base_desired: (4, 4) rHe at the desired camera pose.
        camera_in_base_desired: (4, 4) camera pose to reach.
    """

    object_in_base: FloatArray = field(repr=False)
    flange_in_base_initial: FloatArray = field(repr=False)
    flange_in_base_desired: FloatArray = field(repr=False)
    camera_in_base_desired: FloatArray = field(repr=False)

    @classmethod
    def compute(
        cls,
        robot: Robot,
        q_initial: Any,
        object_in_camera_initial: Any,
        object_in_camera_desired: Any,
    ) -> PoseChain:
        """Run eqs. (1)-(5) for a robot at ``q_initial`` (n,) [rad]."""
        flange0 = robot.flange_pose(q_initial)
        mount = robot.camera_in_flange
        obj = flange0 @ mount @ as_transform(object_in_camera_initial, "object_in_camera_initial")
        desired = as_transform(object_in_camera_desired, "object_in_camera_desired")
        flange1 = obj @ inverse(desired) @ inverse(mount)
        return cls(obj, flange0, flange1, flange1 @ mount)
