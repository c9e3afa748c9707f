"""Joint-space interpolators simulating a robot controller between sparse waypoints.

Every interpolator implements :class:`Interpolator`: ``sample(waypoints, limits, fps)``
returns a :class:`Trajectory` sampled at the camera frame rate, with every waypoint an
exact sample, and ``position(waypoints, limits, times)`` evaluates the same
continuous-time motion anywhere. Use :func:`make_interpolator` to build one by name.
"""

from visway.trajectory.base import Interpolator, PiecewiseInterpolator, SegmentPlan, Trajectory
from visway.trajectory.cartesian import (
    CartesianKinematics,
    CartesianLinearInterpolator,
    NearestIkKinematics,
)
from visway.trajectory.hermite import HermiteInterpolator
from visway.trajectory.joint_linear import JointLinearInterpolator
from visway.trajectory.joint_sequential import JointSequentialInterpolator
from visway.trajectory.lspb import LSPBInterpolator
from visway.trajectory.quintic import QuinticInterpolator
from visway.trajectory.registry import INTERPOLATION_NAMES, make_interpolator

__all__ = [
    "INTERPOLATION_NAMES",
    "CartesianKinematics",
    "CartesianLinearInterpolator",
    "HermiteInterpolator",
    "Interpolator",
    "JointLinearInterpolator",
    "JointSequentialInterpolator",
    "LSPBInterpolator",
    "NearestIkKinematics",
    "PiecewiseInterpolator",
    "QuinticInterpolator",
    "SegmentPlan",
    "Trajectory",
    "make_interpolator",
]
