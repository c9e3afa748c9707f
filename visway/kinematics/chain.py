"""The arm chain as plain arrays, the form the Numba kernels take."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from visway._kernels import Chain
from visway.typing import FloatArray, IntArray

__all__ = ["JOINT_PRISMATIC", "JOINT_REVOLUTE", "KinematicChain", "axis_coupling"]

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

    def kernel_chain(self) -> Chain:
        """The chain as the Numba kernels take it (the same arrays, not copies)."""
        return Chain(self.placements, self.axes, self.joint_types, self.tip)


def axis_coupling(chain: KinematicChain, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """Bounds on how fast each joint moves the axes of the joints after it.

    ``out[i, j]`` (``i < j``) bounds the speed of joint ``j``'s origin per unit speed of
    joint ``i`` in any configuration within the limits: 1 for a prismatic joint ``i``;
    otherwise the distance of ``o_j`` from ``o_i``, at most the sum of the placement offsets
    between them plus the largest travel of any prismatic joint in between. Zero on and
    below the diagonal.

    Args:
        chain: The chain.
        lower: (n,) lower position limits [rad or m].
        upper: (n,) upper position limits [rad or m].

    Returns:
        (n, n) coupling [m/rad, or 1 for prismatic rows].
    """
    n = chain.placements.shape[0]
    offsets = np.linalg.norm(chain.placements[:, :3, 3], axis=1)
    prismatic = chain.joint_types == JOINT_PRISMATIC
    travel = np.where(prismatic, np.maximum(np.abs(lower), np.abs(upper)), 0.0)
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = (
                1.0
                if prismatic[i]
                else float(offsets[i + 1 : j + 1].sum() + travel[i + 1 : j].sum())
            )
    out.setflags(write=False)
    return out
