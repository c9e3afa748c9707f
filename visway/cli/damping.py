"""The paper's damping comparison: virtual IBVS with damped least squares and without."""

from __future__ import annotations

from visway.planning.ibvs import IbvsOptions, desired_normalised_points, run_ibvs
from visway.planning.task import Task

__all__ = ["damping_comparison"]


def damping_comparison(task: Task) -> str:
    """Run virtual IBVS with damped least squares and with the plain pseudo-inverse."""
    chain = task.pose_chain()
    checker = task.checker()
    target_xy = desired_normalised_points(task.camera, task.target, task.object_in_camera_desired)
    lines = ["  robot-Jacobian inverse during virtual IBVS:"]
    for use_dls in (True, False):
        run = run_ibvs(
            task.robot,
            task.camera,
            checker.points_in_base,
            target_xy,
            chain.camera_in_base_desired,
            task.q_initial,
            IbvsOptions(use_dls=use_dls),
        )
        lines.append(
            f"    {'damped least squares' if use_dls else 'plain pseudo-inverse':<21}: "
            f"{run.outcome} at iteration {run.iterations}, min singular value "
            f"{run.min_singular_value:.2g}, largest joint step {run.max_joint_step_rad:.4f} rad, "
            f"final error {run.pixel_rms[-1]:.3f} px"
        )
    return "\n".join(lines)
