"""Occlusion and collision over the whole continuous motion, by conservative advancement.

The planner tests occlusion and collision at sampled instants (:mod:`visway.vision.scene`);
:func:`scene_clearance` proves more, for the interpolations whose joints move monotonically
between two instants (:data:`visway.planning.motion_check.BOUNDED_INTERPOLATIONS`):

* The clearance ``c(q)`` of a joint state (:meth:`visway.vision.scene.SceneChecker.clearance`)
  is the smallest of: every collision pair's
  distance minus the safety distance (``pinocchio.computeDistances``), and every sight
  line's distance to every occluder (``coal.distance``: obstacles, the floor, the other
  target boxes, the links that block lines).
* Between two instants ``q_a``, ``q_b`` every point of the arm (its collision geometry,
  the camera point, and so every point of a sight line, which moves at most as far as the
  camera) moves at most ``D = sum_i R_i |q_b,i - q_a,i|`` (``R_i``: the largest distance of
  any of that geometry from joint ``i``'s axis in any configuration, from the chain's
  placement offsets and each geometry's bounding sphere; 1 for a prismatic joint). Two
  moving things come at most ``2 D`` closer, so ``c >= c(q_a) - 2 D`` on the whole interval
  (likewise from ``q_b``).
* Instants start at 10x the frame rate (waypoints included); an interval that neither end
  proves is split at its middle time until every interval is proven, an instant has no
  clearance (then the motion is not free), or ``max_instants`` or ``max_seconds`` are spent
  (then unproven).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from visway.kinematics.chain import JOINT_PRISMATIC, axis_coupling
from visway.kinematics.limits import JointLimits
from visway.planning.budget import clock
from visway.planning.motion_check import BOUNDED_INTERPOLATIONS
from visway.trajectory import Interpolator
from visway.typing import FloatArray
from visway.vision.scene import SceneChecker

__all__ = ["SceneClearance", "motion_radii", "scene_clearance"]


class SceneClearance(NamedTuple):
    """The result of :func:`scene_clearance`.

    Attributes:
        proven: No occlusion and no collision at any instant of the motion.
        free_at_instants: No instant checked had a non-positive clearance.
        min_clearance_m: Smallest clearance at the checked instants [m].
        worst_time_s: Where it lies [s].
        instants: Instants checked.
        reason: Why not proven (``""`` when proven).
    """

    proven: bool
    free_at_instants: bool
    min_clearance_m: float
    worst_time_s: float
    instants: int
    reason: str

    def to_dict(self) -> dict[str, object]:
        """The ``scene_clearance`` object of a plan file."""
        return {
            "proven": self.proven,
            "free_at_instants": self.free_at_instants,
            "min_clearance_m": float(self.min_clearance_m),
            "worst_time_s": float(self.worst_time_s),
            "instants": int(self.instants),
            "reason": self.reason,
        }


def motion_radii(checker: SceneChecker) -> FloatArray:
    """``R_i`` (n,): how far [m per rad, or 1 per m] any moving geometry is from joint ``i``."""
    robot = checker.robot
    chain = robot.chain
    coupling = axis_coupling(chain, robot.limits.lower, robot.limits.upper)
    n = robot.dof
    reach = np.zeros(n)  # per chain joint: the farthest moving geometry from its origin
    for obj in checker.world.geometry.geometryObjects:
        joint = int(obj.parentJoint) - 1
        if joint < 0:
            continue
        geometry = obj.geometry
        geometry.computeLocalAABB()
        centre = obj.placement.act(np.array(geometry.aabb_center))
        reach[joint] = max(reach[joint], float(np.linalg.norm(centre) + geometry.aabb_radius))
    radii = np.zeros(n)
    for i in range(n):
        if chain.joint_types[i] == JOINT_PRISMATIC:
            radii[i] = 1.0
            continue
        radii[i] = (
            max((coupling[i, j] if j > i else 0.0) + reach[j] for j in range(i, n) if reach[j] > 0)
            if np.any(reach[i:] > 0)
            else 0.0
        )
    return radii


def scene_clearance(
    checker: SceneChecker,
    interpolator: Interpolator,
    waypoints: FloatArray,
    limits: JointLimits,
    fps: float,
    max_instants: int = 20_000,
    max_seconds: float = 3.0,
) -> SceneClearance:
    """Prove the motion through ``waypoints`` (M, n) free of occlusion and collision.

    Args:
        checker: The task's scene checker.
        interpolator: The controller's interpolation.
        waypoints: (M, n) joints [rad].
        limits: Joint limits (the interpolator's timing).
        fps: Camera frame rate [1/s]; instants start at 10x.
        max_instants: Most instants to check.
        max_seconds: Most wall time [s], less kernel compilation (distances between
            triangle-mesh links are slow: 12.7 ms per instant for the UR5 in the benchmark
            cell); beyond it the motion is not proven (``reason="budget"``), which leaves the
            sampled checks.
    """
    stop = clock() + max_seconds  # compiling kernels is not checking
    wp = np.asarray(waypoints, dtype=np.float64)
    traj = interpolator.sample(wp, limits, fps * 10.0)
    t, q = list(np.asarray(traj.t, dtype=np.float64)), list(np.asarray(traj.q))
    clearance: list[float] = []
    for qk in q:
        if clock() > stop:
            low = float(min(clearance, default=np.inf))
            return SceneClearance(False, low > 0, low, 0.0, len(clearance), "budget")
        clearance.append(checker.clearance(qk))
    worst = int(np.argmin(clearance))
    if clearance[worst] <= 0:
        return SceneClearance(False, False, clearance[worst], t[worst], len(t), "blocked")
    if interpolator.name not in BOUNDED_INTERPOLATIONS:
        return SceneClearance(
            False, True, clearance[worst], t[worst], len(t), "joints not monotone"
        )
    radii = motion_radii(checker)
    pending = list(range(len(t) - 1))
    while pending:
        k = pending.pop()
        step = 2.0 * float(radii @ np.abs(q[k + 1] - q[k]))
        if max(clearance[k], clearance[k + 1]) > step:
            continue
        if len(t) >= max_instants or clock() > stop:
            low = float(min(clearance))
            return SceneClearance(False, True, low, t[int(np.argmin(clearance))], len(t), "budget")
        mid = 0.5 * (t[k] + t[k + 1])
        qm = interpolator.position(wp, limits, [mid])[0]
        cm = checker.clearance(qm)
        t.insert(k + 1, mid)
        q.insert(k + 1, qm)
        clearance.insert(k + 1, cm)
        if cm <= 0:
            return SceneClearance(False, False, cm, mid, len(t), "blocked")
        pending = [j + 1 if j > k else j for j in pending] + [k, k + 1]
    worst = int(np.argmin(clearance))
    return SceneClearance(True, True, clearance[worst], t[worst], len(t), "")
