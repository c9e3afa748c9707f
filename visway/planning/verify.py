"""Independent re-verification of a motion with the plain reference implementation."""

from __future__ import annotations

import numpy as np

from visway._checks import number_in_range
from visway.kinematics.robot import Robot
from visway.planning.results import Verification
from visway.trajectory import Interpolator
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.reference import reference_margins
from visway.vision.scene import COLLIDES, OCCLUDED
from visway.vision.scene_reference import ReferenceScene

__all__ = ["verify_motion"]


#: Relative slack on the velocity limits when checking sampled finite differences.
VELOCITY_TOLERANCE = 1e-6


def verify_motion(
    robot: Robot,
    camera: Camera,
    points_in_base: FloatArray,
    interpolator: Interpolator,
    waypoints: FloatArray,
    factor: float = 10.0,
    scene: ReferenceScene | None = None,
) -> Verification:
    """Re-sample the motion through ``waypoints`` at ``factor`` x the frame rate and check it.

    Uses :func:`visway.vision.reference.reference_margins` (Pinocchio FK per sample, NumPy
    projection), not the Numba kernel.

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) target vertices in the base frame [m].
        interpolator: The controller's interpolation.
        waypoints: (M, n) joints [rad].
        factor: Sampling rate multiple of ``camera.fps`` (1 to 10,000).
        scene: The cell's plain occlusion and collision twin: every sample in view is
            also tested for both (a blocked sample counts as margin ``-inf``).

    Returns:
        The verification record.

    Raises:
        InvalidInputError: ``factor`` is not a number from 1 to 10,000.
    """
    factor = number_in_range(factor, 1.0, 10_000.0, "verification factor")
    traj = interpolator.sample(
        np.asarray(waypoints, dtype=np.float64), robot.limits, camera.fps * factor
    )
    margins = reference_margins(robot, camera, points_in_base, traj.q)
    codes = np.zeros(margins.shape[0], dtype=np.int64)
    if scene is not None:
        seen = np.flatnonzero(margins >= 0.0)
        codes[seen] = scene.status(traj.q[seen])
        margins = np.where(codes != 0, -np.inf, margins)
    worst = int(np.argmin(margins))
    within = robot.limits.within(traj.q)
    dt = np.diff(traj.t)
    dq = np.abs(np.diff(traj.q, axis=0))
    moving = dt > 1e-12
    speed_ok = bool(
        np.all(
            dq[moving]
            <= robot.limits.velocity * dt[moving, None] * (1 + VELOCITY_TOLERANCE) + 1e-12
        )
    )
    min_margin = float(margins[worst])
    return Verification(
        factor=float(factor),
        samples=int(traj.q.shape[0]),
        min_margin_px=min_margin,
        worst_time_s=float(traj.t[worst]),
        within_limits=within,
        within_velocity=speed_ok,
        passed=bool(min_margin >= 0 and within and speed_ok),
        occluded_samples=int(np.count_nonzero(codes == OCCLUDED)),
        colliding_samples=int(np.count_nonzero(codes == COLLIDES)),
    )
