"""What the Cartesian interpolator needs from the robot: forward and inverse kinematics.

:class:`visway.kinematics.robot.Robot` provides both protocols.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from visway.trajectory.sampled import FloatArray

__all__ = ["CartesianKinematics", "NearestIkKinematics"]


@runtime_checkable
class CartesianKinematics(Protocol):
    """Forward and (all-solution) inverse kinematics of the flange."""

    def flange_pose(self, q: FloatArray) -> FloatArray:
        """Flange pose in the base frame, (4, 4), for joint values ``q`` (n,) [rad]."""
        ...

    def ik_solutions(self, flange_in_base: FloatArray) -> FloatArray:
        """All joint solutions (K, n) [rad] reaching the (4, 4) flange pose.

        May return K = 0 rows or raise :class:`~visway.errors.UnreachablePoseError`
        when the pose is out of reach.
        """
        ...


@runtime_checkable
class NearestIkKinematics(Protocol):
    """Kinematics that can also solve IK locally: one solution near a hint.

    :class:`visway.kinematics.robot.Robot` is one. Without a closed form (``has_closed_form_ik``
    False), :class:`CartesianLinearInterpolator` tracks its lines with ``ik_nearest``.
    """

    @property
    def has_closed_form_ik(self) -> bool:
        """Whether :meth:`CartesianKinematics.ik_solutions` is a closed form (cheap, exact)."""
        ...

    def ik_nearest(self, flange_in_base: FloatArray, q_hint: FloatArray) -> FloatArray:
        """One joint solution (n,) [rad] of the (4, 4) flange pose near ``q_hint`` (n,).

        Raises :class:`~visway.errors.UnreachablePoseError` when there is none.
        """
        ...
