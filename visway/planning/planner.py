"""The planner: pose chain, IK enumeration, candidate simulation, selection, waypoints."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from visway.errors import InvalidInputError, NoVisiblePlanError
from visway.planning.results import Candidate, Plan, Verification
from visway.planning.selection import evaluate_candidates
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.planning.waypoints import WaypointOptions, plan_with_waypoints
from visway.trajectory import Interpolator, make_interpolator
from visway.vision.visibility import VisibilityChecker

__all__ = ["PlannerOptions", "plan"]


@dataclass(frozen=True)
class PlannerOptions:
    """Planner settings.

    Attributes:
        verify_factor: Re-check the returned plan with the reference implementation at this
            multiple of the frame rate (>= 1); ``None`` skips the re-check.
        use_waypoints: When no IK solution keeps the target in view, search for waypoints
            with virtual IBVS (otherwise raise :class:`NoVisiblePlanError`).
        waypoints: Settings of the waypoint search and its IBVS run.
    """

    verify_factor: float | None = 10.0
    use_waypoints: bool = True
    waypoints: WaypointOptions = field(default_factory=WaypointOptions)

    def __post_init__(self) -> None:
        if self.verify_factor is not None and not (
            np.isfinite(self.verify_factor) and self.verify_factor >= 1
        ):
            raise InvalidInputError(
                f"verify_factor must be >= 1 or None, got {self.verify_factor!r}",
                received=self.verify_factor,
                expected=">= 1 or None",
            )


def _verified_choice(
    task: Task,
    candidates: tuple[Candidate, ...],
    interpolator: Interpolator,
    checker: VisibilityChecker,
    factor: float | None,
) -> tuple[Candidate | None, Verification | None, tuple[Candidate, ...]]:
    """The nearest visible candidate that also passes the re-check between frames.

    Candidates visible at the frame rate but not between frames are re-labelled.
    """
    visible = sorted((c for c in candidates if c.visible), key=lambda c: c.joint_distance)
    if factor is None:
        return (visible[0] if visible else None), None, candidates
    updated = list(candidates)
    for cand in visible:
        check = verify_motion(
            task.robot,
            task.camera,
            checker.points_in_base,
            interpolator,
            np.stack([task.q_initial, cand.q]),
            factor,
        )
        if check.passed:
            return cand, check, tuple(updated)
        updated[updated.index(cand)] = replace(
            cand,
            visible=False,
            verdict="loses_target",
            detail=f"loses the target between frames (min margin {check.min_margin_px:.2f} px "
            f"at {factor:g}x the frame rate)",
        )
    return None, None, tuple(updated)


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
            holds the candidates (or the IBVS run when that failed).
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
    chosen, verification, candidates = _verified_choice(
        task, candidates, interpolator, checker, options.verify_factor
    )
    if chosen is not None:
        return Plan(
            task_name=task.name,
            interpolation=task.interpolation,
            waypoints=np.stack([task.q_initial, chosen.q]),
            trajectory=trajectories[chosen.index],
            candidates=candidates,
            chosen_index=chosen.index,
            visible=True,
            min_margin_px=float(
                chosen.min_margin_px if chosen.min_margin_px is not None else np.nan
            ),
            object_in_base=chain.object_in_base,
            verification=verification,
        )
    in_limits = [c for c in candidates if c.within_limits]
    if not options.use_waypoints or not in_limits:
        reason = "no_candidate_in_limits" if not in_limits else "all_candidates_lose_target"
        raise NoVisiblePlanError(
            f"none of the {len(candidates)} IK solutions keeps the target in view "
            f"({len(in_limits)} within joint limits)",
            reason=reason,
            partial=candidates,
            received=[c.verdict for c in candidates],
            expected="at least one visible candidate",
        )
    return plan_with_waypoints(
        task, candidates, interpolator, checker, options.verify_factor, options.waypoints
    )
