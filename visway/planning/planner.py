"""The planner: pose chain, IK enumeration, candidate simulation, selection, waypoints."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from visway._checks import number_in_range
from visway.errors import InvalidInputError, NoVisiblePlanError
from visway.planning.motion_check import MotionCheckOptions, MotionMargin, motion_margin
from visway.planning.results import Candidate, Plan, Verification
from visway.planning.selection import evaluate_candidates
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.planning.waypoints import WaypointOptions, plan_with_waypoints
from visway.trajectory import Interpolator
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
        motion: Settings of the continuous-motion margin every accepted motion must pass
            (:mod:`visway.planning.motion_check`).
    """

    verify_factor: float | None = 10.0
    use_waypoints: bool = True
    waypoints: WaypointOptions = field(default_factory=WaypointOptions)
    motion: MotionCheckOptions = field(default_factory=MotionCheckOptions)

    def __post_init__(self) -> None:
        if self.verify_factor is not None:
            number_in_range(self.verify_factor, 1.0, 10_000.0, "verify_factor")
        for name, kind in (("waypoints", WaypointOptions), ("motion", MotionCheckOptions)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidInputError(
                    f"{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}",
                    received=type(getattr(self, name)).__name__,
                    expected=kind.__name__,
                )


def _verified_choice(
    task: Task,
    candidates: tuple[Candidate, ...],
    interpolator: Interpolator,
    checker: VisibilityChecker,
    options: PlannerOptions,
) -> tuple[Candidate | None, MotionMargin | None, Verification | None, tuple[Candidate, ...]]:
    """The nearest candidate visible at every instant that also passes the re-check.

    Candidates visible at the frames but not over the whole motion are re-labelled.
    """
    visible = sorted((c for c in candidates if c.visible), key=lambda c: c.joint_distance)
    updated = list(candidates)
    limits, fps = task.robot.limits, task.camera.fps
    for cand in visible:
        waypoints = np.stack([task.q_initial, cand.q])
        margin = motion_margin(checker, interpolator, waypoints, limits, fps, options.motion)
        check = None
        if margin.visible and options.verify_factor is not None:
            check = verify_motion(
                task.robot,
                task.camera,
                checker.points_in_base,
                interpolator,
                waypoints,
                options.verify_factor,
            )
        if margin.visible and (check is None or check.passed):
            chosen = replace(cand, min_margin_px=margin.min_margin_px)
            updated[updated.index(cand)] = chosen
            return chosen, margin, check, tuple(updated)
        why = (
            f"loses the target between frames (margin {margin.min_margin_px:.2f} px "
            f"at t = {margin.worst_time_s:.3f} s over the whole motion, {margin.method})"
            if not margin.visible
            else f"fails the re-check at {options.verify_factor:g}x the frame rate "
            f"(min margin {check.min_margin_px:.2f} px)"
            if check is not None
            else ""
        )
        updated[updated.index(cand)] = replace(
            cand,
            visible=False,
            verdict="loses_target",
            min_margin_px=margin.min_margin_px,
            detail=why,
        )
    return None, None, None, tuple(updated)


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
    interpolator = task.interpolator()
    solutions = robot.ik_solutions(chain.flange_in_base_desired)
    candidates, trajectories = evaluate_candidates(
        task.q_initial, solutions, robot.limits, interpolator, checker, camera.fps
    )
    chosen, margin, verification, candidates = _verified_choice(
        task, candidates, interpolator, checker, options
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
            min_margin_px=margin.min_margin_px if margin is not None else np.nan,
            object_in_base=chain.object_in_base,
            verification=verification,
            margin=margin,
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
        task,
        candidates,
        interpolator,
        checker,
        options.verify_factor,
        options.waypoints,
        options.motion,
    )
