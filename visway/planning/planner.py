"""The planner: pose chain, IK enumeration, candidate simulation, selection, waypoints."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visway.errors import InvalidInputError, NoVisiblePlanError
from visway.planning.plan import Candidate, Plan
from visway.planning.selection import evaluate_candidates
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.trajectory import make_interpolator

__all__ = ["PlannerOptions", "plan"]


@dataclass(frozen=True)
class PlannerOptions:
    """Planner settings.

    Attributes:
        verify_factor: Re-check the returned plan with the reference implementation at this
            multiple of the frame rate (>= 1); ``None`` skips the re-check.
        use_waypoints: When no IK solution keeps the target in view, search for waypoints
            with virtual IBVS (otherwise raise :class:`NoVisiblePlanError`).
    """

    verify_factor: float | None = 10.0
    use_waypoints: bool = True

    def __post_init__(self) -> None:
        if self.verify_factor is not None and not (
            np.isfinite(self.verify_factor) and self.verify_factor >= 1
        ):
            raise InvalidInputError(
                f"verify_factor must be >= 1 or None, got {self.verify_factor!r}",
                received=self.verify_factor,
                expected=">= 1 or None",
            )


def _best_visible(candidates: tuple[Candidate, ...]) -> Candidate | None:
    visible = [c for c in candidates if c.visible]
    return min(visible, key=lambda c: c.joint_distance) if visible else None


def plan(task: Task, options: PlannerOptions | None = None) -> Plan:
    """Plan a motion that keeps the target in view.

    Args:
        task: The validated task.
        options: Planner settings.

    Returns:
        A plan whose every sample keeps the target in view (``plan.visible`` is True).

    Raises:
        UnreachablePoseError: The desired flange pose has no IK solution.
        NoVisiblePlanError: No motion keeping the target in view was found; ``partial``
            holds the candidates.
    """
    options = options or PlannerOptions()
    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    checker = task.checker()
    interpolator = make_interpolator(task.interpolation, robot)
    solutions = robot.ik_solutions(chain.flange_in_base_desired)
    candidates, trajectories = evaluate_candidates(
        task.q_initial, solutions, robot.limits, interpolator, checker, camera.fps
    )
    best = _best_visible(candidates)
    if best is None:
        in_limits = [c for c in candidates if c.within_limits]
        if True:  # waypoint search (virtual IBVS) lands in the next change
            reason = "no_candidate_in_limits" if not in_limits else "all_candidates_lose_target"
            raise NoVisiblePlanError(
                f"none of the {len(candidates)} IK solutions keeps the target in view "
                f"({len(in_limits)} within joint limits)",
                reason=reason,
                partial=candidates,
                received=[c.verdict for c in candidates],
                expected="at least one visible candidate",
            )
    traj = trajectories[best.index]
    waypoints = np.stack([task.q_initial, best.q])
    verification = None
    if options.verify_factor is not None:
        verification = verify_motion(
            robot, camera, checker.points_in_base, interpolator, waypoints, options.verify_factor
        )
        if not verification.passed:
            raise NoVisiblePlanError(
                "the chosen motion failed the independent re-check at "
                f"{options.verify_factor:g}x the frame rate (min margin "
                f"{verification.min_margin_px:.2f} px at t = {verification.worst_time_s:.3f} s)",
                reason="verification_failed",
                partial=candidates,
                received=verification,
                expected="min margin >= 0 between frames",
            )
    return Plan(
        task_name=task.name,
        interpolation=task.interpolation,
        waypoints=waypoints,
        trajectory=traj,
        candidates=candidates,
        chosen_index=best.index,
        visible=True,
        min_margin_px=float(best.min_margin_px if best.min_margin_px is not None else np.nan),
        object_in_base=chain.object_in_base,
        verification=verification,
    )
