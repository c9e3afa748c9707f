"""The strategies after ``direct``: each returns a proven plan or raises NoVisiblePlanError.

* ``ibvs``: the paper's virtual IBVS and the eq. (13) recursion (:mod:`visway.planning.waypoints`);
* ``constrained_ibvs``: the same recursion on a constrained IBVS path
  (:mod:`visway.planning.constrained_ibvs`);
* ``sampling``: the joint-space search (:mod:`visway.planning.sampling`).

Every plan is shortened to the fewest waypoints when asked (:mod:`visway.planning.shortcut`)
and leaves through :func:`finish_path`: the margin over the whole motion proven, the sampled
re-check with the reference path passed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from visway.errors import NoVisiblePlanError
from visway.planning.budget import clock
from visway.planning.constrained_ibvs import run_constrained_ibvs
from visway.planning.edges import EdgeChecker
from visway.planning.ibvs import desired_normalised_points
from visway.planning.options import PlannerOptions
from visway.planning.refine import eliminate_waypoints, optimise_waypoints
from visway.planning.results import Candidate, Plan
from visway.planning.sampling import sampling_search
from visway.planning.scene_motion import scene_clearance
from visway.planning.shortcut import fewest_waypoints
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.planning.waypoints import plan_with_waypoints
from visway.typing import FloatArray

__all__ = [
    "finish_path",
    "ibvs_plan",
    "optimised",
    "sampling_plan",
    "shorten",
    "with_clearance",
]


def finish_path(
    task: Task,
    candidates: tuple[Candidate, ...],
    goal_index: int,
    waypoints: FloatArray,
    edges: EdgeChecker,
    options: PlannerOptions,
    template: Plan | None = None,
) -> Plan:
    """The plan through ``waypoints`` (M, n), proven and re-checked, or NoVisiblePlanError."""
    robot = task.robot
    margin = edges.proven(waypoints)
    if margin is None or not margin.visible:
        raise NoVisiblePlanError(
            "the motion through the waypoints is not visible at every instant",
            reason="not_proven",
            partial={"waypoints": waypoints},
            received=None if margin is None else margin.min_margin_px,
            expected="margin >= 0 over the whole motion",
        )
    verification = None
    if options.verify_factor is not None:
        verification = verify_motion(
            robot,
            task.camera,
            edges.checker.points_in_base,
            edges.interpolator,
            waypoints,
            options.verify_factor,
            task.reference_scene(),
        )
        if not verification.passed:
            raise NoVisiblePlanError(
                f"the motion failed the re-check at {options.verify_factor:g}x the frame rate",
                reason="verification_failed",
                partial={"waypoints": waypoints},
                received=verification,
                expected="min margin >= 0 between frames",
            )
    traj = edges.interpolator.sample(waypoints, robot.limits, task.camera.fps)
    base = template or Plan(
        task_name=task.name,
        interpolation=task.interpolation,
        waypoints=waypoints,
        trajectory=traj,
        candidates=candidates,
        chosen_index=goal_index,
        visible=True,
        min_margin_px=margin.min_margin_px,
        object_in_base=edges.checker.object_in_base,
    )
    return with_clearance(
        task,
        replace(
            base,
            waypoints=waypoints,
            trajectory=traj,
            candidates=candidates,
            chosen_index=goal_index,
            min_margin_px=margin.min_margin_px,
            margin=margin,
            verification=verification,
            scene_clearance=None,
        ),
    )


def with_clearance(task: Task, result: Plan) -> Plan:
    """``result`` with occlusion and collision over its whole motion (with obstacles).

    Raises:
        NoVisiblePlanError: An instant between the sampled ones is occluded or collides
            (``reason="blocked_between_instants"``).
    """
    checker = task.scene_checker()
    if checker is None or result.scene_clearance is not None:
        return result
    clearance = scene_clearance(
        checker, task.interpolator(), result.waypoints, task.robot.limits, task.camera.fps
    )
    if not clearance.free_at_instants:
        raise NoVisiblePlanError(
            f"the motion is occluded or collides at t = {clearance.worst_time_s:.3f} s, "
            "between the sampled instants",
            reason="blocked_between_instants",
            partial={"waypoints": result.waypoints},
            received=clearance,
            expected="no occlusion or collision over the whole motion",
        )
    return replace(result, scene_clearance=clearance)


def shorten(task: Task, result: Plan, edges: EdgeChecker, options: PlannerOptions) -> Plan:
    """``result`` with the fewest waypoints its own path allows (unchanged if none fewer)."""
    if result.waypoint_count <= 2:
        return result
    path = result.waypoints
    keep: list[int] | None = None
    if result.ibvs is not None and result.ibvs.path is not None:
        path = np.array(result.ibvs.path)
        path[-1] = result.waypoints[-1]
        keep = sorted(
            {int(np.argmin(np.linalg.norm(path - w, axis=1))) for w in result.waypoints[:-1]}
            | {path.shape[0] - 1}
        )
    shorter = fewest_waypoints(path, edges, keep=keep)
    if shorter.shape[0] >= result.waypoint_count:
        return result
    try:
        return finish_path(
            task, result.candidates, result.chosen_index, shorter, edges, options, result
        )
    except NoVisiblePlanError:
        return result


def optimised(
    task: Task, result: Plan, edges: EdgeChecker, options: PlannerOptions, deadline: float
) -> Plan:
    """``result``, or a plan with fewer inserted waypoints found by moving them.

    Runs when ``result`` has more than ``options.sampling.optimise_above`` inserted waypoints,
    for at most ``options.sampling.optimise_time_s`` (and never past ``deadline``): first
    :func:`eliminate_waypoints` from the plan's waypoints, then, while more than
    ``optimise_above`` remain, :func:`optimise_waypoints` from the IBVS path when there is
    one, the plan's waypoints and the eliminated ones.
    """
    settings = options.sampling
    inserted = result.waypoint_count - 2
    if inserted <= settings.optimise_above or settings.optimise_time_s <= 0.0:
        return result
    paths = [result.waypoints]
    if result.ibvs is not None and result.ibvs.path is not None:
        paths.insert(0, np.vstack([np.asarray(result.ibvs.path)[:-1], result.waypoints[-1:]]))
    stop = min(deadline, clock() + settings.optimise_time_s)
    fewer = eliminate_waypoints(result.waypoints, edges, stop)
    count = inserted if fewer is None else fewer.shape[0] - 2
    if count > settings.optimise_above:
        seeds = paths if fewer is None else [*paths, fewer]
        fresh = optimise_waypoints(seeds, edges, stop, count, options.seed)
        fewer = fresh if fresh is not None else fewer
    if fewer is None:
        return result
    try:
        better = finish_path(
            task, result.candidates, result.chosen_index, fewer, edges, options, result
        )
    except NoVisiblePlanError:
        return result
    return replace(better, extra={**result.extra, "optimised_from": inserted})


def ibvs_plan(
    task: Task,
    candidates: tuple[Candidate, ...],
    edges: EdgeChecker,
    options: PlannerOptions,
    constrained: bool,
) -> Plan:
    """The waypoint recursion on a virtual IBVS path (the paper's or the constrained one)."""
    ibvs = None
    if constrained:
        chain = task.pose_chain()
        ibvs = run_constrained_ibvs(
            task.robot,
            task.camera,
            edges.checker.points_in_base,
            desired_normalised_points(task.camera, task.target, task.object_in_camera_desired),
            chain.camera_in_base_desired,
            task.q_initial,
            options.constrained,
        )
    result = plan_with_waypoints(
        task,
        candidates,
        edges.interpolator,
        edges.checker,
        options.verify_factor,
        options.waypoints,
        options.motion,
        ibvs,
    )
    return shorten(task, result, edges, options) if options.shorten else result


def sampling_plan(
    task: Task,
    candidates: tuple[Candidate, ...],
    edges: EdgeChecker,
    options: PlannerOptions,
    deadline: float,
    rrt: bool = True,
    fewer_than: int | None = None,
) -> Plan:
    """The joint-space search towards every in-limit IK solution of the goal at once.

    ``rrt=False`` runs the informed candidates (and a joint-by-joint controller's rounds)
    only: the planner uses it to look for a sparser plan than an IBVS strategy found, with
    fewer waypoints than ``fewer_than``.
    """
    goals = [c for c in candidates if c.within_limits]
    if not goals:
        raise NoVisiblePlanError(
            "no IK solution of the goal within the joint limits",
            reason="no_candidate_in_limits",
            expected="an in-limit goal",
        )
    found = sampling_search(
        task,
        np.stack([c.q for c in goals]),
        edges,
        deadline,
        options.seed,
        options.sampling,
        rrt,
        fewer_than,
    )
    if found.path is None or found.goal is None:
        raise NoVisiblePlanError(
            f"the joint-space search found no visible motion before the deadline ({found.detail})",
            reason="sampling_exhausted",
            received=found.detail,
            expected="a path",
        )
    goal = goals[found.goal]
    path = found.path
    if options.shorten or found.method.endswith("unproven"):
        path = fewest_waypoints(path, edges)
    result = finish_path(task, candidates, goal.index, path, edges, options)
    return replace(result, extra={**result.extra, "search": found.method})


def remaining(deadline: float) -> float:
    """Seconds left before ``deadline`` (a :func:`~visway.planning.budget.clock` value)."""
    return deadline - clock()
