"""The arm chain as plain arrays, the form the Numba kernels take."""

from __future__ import annotations

from dataclasses import dataclass, field

from visway.typing import FloatArray, IntArray

__all__ = ["JOINT_PRISMATIC", "JOINT_REVOLUTE", "KinematicChain"]

#: ``KinematicChain.joint_types`` value of a revolute joint.
JOINT_REVOLUTE = 0
#: ``KinematicChain.joint_types`` value of a prismatic joint.
JOINT_PRISMATIC = 1


@dataclass(frozen=True, eq=False)
class KinematicChain:
    """A serial chain as plain arrays, the form the Numba kernels take.

    Camera pose: ``T = P_1 M_1(q_1) P_2 M_2(q_2) ... P_n M_n(q_n) tip`` where ``P_i`` is
    ``placements[i]`` (joint ``i`` in its parent joint, (4, 4)), ``M_i`` the joint motion
    (rotation about or translation along ``axes[i]``) and ``tip`` the camera in the last
    joint frame.

    Attributes:
        placements: (n, 4, 4) joint placements in the parent joint frame.
        axes: (n, 3) unit joint axes in the joint frame.
        joint_types: (n,) int64, ``JOINT_REVOLUTE`` or ``JOINT_PRISMATIC``.
        tip: (4, 4) pose of the camera in the last joint frame.
    """

    placements: FloatArray = field(repr=False)
    axes: FloatArray = field(repr=False)
    joint_types: IntArray = field(repr=False)
    tip: FloatArray = field(repr=False)
