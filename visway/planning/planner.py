"""The planner: IK candidates (eq. 7), then the strategies in order until one plans."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import NoReturn

import numpy as np

from visway.errors import CertificationError, NoVisiblePlanError
from visway.planning.blends import certify_corners
from visway.planning.budget import clock, compile_seconds
from visway.planning.certificate import certificate_from
from visway.planning.edges import EdgeChecker
from visway.planning.linear_blends import certify_linear_corners
from visway.planning.motion_check import CERTIFIABLE_INTERPOLATIONS, MotionMargin, motion_margin
from visway.planning.options import PlannerOptions
from visway.planning.results import Candidate, Plan, StrategyAttempt, Verification
from visway.planning.robust import robust_task, task_reduction
from visway.planning.scene_motion import SceneClearance, scene_clearance
from visway.planning.selection import evaluate_candidates
from visway.planning.strategies import ibvs_plan, optimised, sampling_plan, with_clearance
from visway.planning.task import Task
from visway.planning.velocity import waypoint_velocities
from visway.planning.verify import verify_motion
from visway.trajectory import Interpolator
from visway.vision.visibility import VisibilityChecker

__all__ = ["PlannerOptions", "plan"]


def _verified_choice(
    task: Task,
    candidates: tuple[Candidate, ...],
    interpolator: Interpolator,
    checker: VisibilityChecker,
    options: PlannerOptions,
) -> tuple[
    Candidate | None,
    MotionMargin | None,
    Verification | None,
    SceneClearance | None,
    tuple[Candidate, ...],
]:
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
                task.reference_scene(),
            )
        clearance = None
        checker_scene = task.scene_checker()
        if margin.visible and (check is None or check.passed) and checker_scene is not None:
            clearance = scene_clearance(checker_scene, interpolator, waypoints, limits, fps)
        passed = margin.visible and (check is None or check.passed)
        if passed and (clearance is None or clearance.free_at_instants):
            chosen = replace(cand, min_margin_px=margin.min_margin_px)
            updated[updated.index(cand)] = chosen
            return chosen, margin, check, clearance, tuple(updated)
        why = (
            f"loses the target between frames (margin {margin.min_margin_px:.2f} px "
            f"at t = {margin.worst_time_s:.3f} s over the whole motion, {margin.method})"
            if not margin.visible
            else f"fails the re-check at {options.verify_factor:g}x the frame rate "
            f"(min margin {check.min_margin_px:.2f} px)"
            if check is not None
            else ""
        )
        verdict = "loses_target"
        if not margin.visible and checker.scene is not None:
            at = interpolator.position(waypoints, limits, [margin.worst_time_s])
            fov, codes = checker.status(at)
            if fov[0] >= 0 and codes[0]:
                verdict = ("loses_target", "occluded", "collides")[int(codes[0])]
                why = f"{verdict} between frames, at t = {margin.worst_time_s:.3f} s"
        if clearance is not None and not clearance.free_at_instants:
            at = interpolator.position(waypoints, limits, [clearance.worst_time_s])
            code = int(checker.status(at)[1][0])
            verdict = ("loses_target", "occluded", "collides")[code] if code else "collides"
            why = f"{verdict} between the sampled instants, at t = {clearance.worst_time_s:.3f} s"
        if margin.visible and check is not None and check.colliding_samples:
            verdict, why = "collides", why + f", {check.colliding_samples} colliding samples"
        elif margin.visible and check is not None and check.occluded_samples:
            verdict, why = "occluded", why + f", {check.occluded_samples} occluded samples"
        updated[updated.index(cand)] = replace(
            cand,
            visible=False,
            verdict=verdict,
            min_margin_px=margin.min_margin_px,
            detail=why,
        )
    return None, None, None, None, tuple(updated)


def plan(
    task: Task,
    options: PlannerOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> Plan:
    """Plan a motion that keeps the target in view, trying the strategies in order.

    ``direct`` (the nearest IK solution whose direct motion is visible, eq. 7), then, when
    none is and waypoints are allowed, ``ibvs`` (the paper's virtual IBVS and eq. 13
    recursion), ``constrained_ibvs`` and ``sampling`` (see
    :class:`visway.planning.options.PlannerOptions`), until one returns a plan whose
    margin over the whole motion is proven ``>= 0`` and which passes the re-check.
    Deterministic for a given ``options.seed`` (unless the time budget cuts a search short).

    With ``options.uncertainty`` the task is planned through the worst-case camera of the
    set (:mod:`visway.planning.robust`), so every margin is the worst case over the set;
    ``plan.certificate`` gives the verdict per segment either way. With a controller
    profile (``task.controller``) every interior waypoint's blend is then certified, shrunk
    or dropped (:func:`visway.planning.blends.certify_corners`, for linear moves
    :func:`visway.planning.linear_blends.certify_linear_corners`, through the same camera) and
    the camera's velocity on both sides of every waypoint is recorded
    (:func:`visway.planning.velocity.waypoint_velocities`).

    Args:
        task: The validated task.
        options: Planner settings.
        progress: Called with one line for people each time a strategy after ``direct``
            starts (long work: ``visway plan`` prints these).

    Returns:
        The plan; ``plan.strategy`` names the strategy that found it and ``plan.attempts``
        what each one tried ended with.

    Raises:
        UnreachablePoseError: The desired flange pose has no IK solution.
        NoVisiblePlanError: No strategy found a visible motion; ``partial`` holds the
            candidates and the attempts (``reason`` is the last strategy's).
        CertificationError: ``options.certify`` with an interpolation that has no bound.
        UncertaintyTooLargeError: The uncertainty set leaves nothing certifiable.
        BlendTooLargeError: The profile's blend takes more than half of a segment.
    """
    options = options or PlannerOptions()
    if options.certify and task.interpolation not in CERTIFIABLE_INTERPOLATIONS:
        raise CertificationError(
            f"--certify: the {task.interpolation} interpolation is sampled only (no "
            "every-instant bound); certifiable: " + ", ".join(sorted(CERTIFIABLE_INTERPOLATIONS)),
            segment=None,
            bound="sampled_only",
            received=task.interpolation,
            expected=sorted(CERTIFIABLE_INTERPOLATIONS),
        )
    reduction = None
    if options.uncertainty is not None:
        reduction = task_reduction(task, options.uncertainty)
        task = robust_task(task, reduction)
    compiled = compile_seconds()
    result = replace(_plan(task, options, progress), uncertainty=reduction)
    compiled = compile_seconds() - compiled  # a cold Numba cache: outside the budget
    result = replace(result, extra={**result.extra, "compile_s": compiled})
    if result.margin is not None:  # every strategy returns its established margin
        certificate = certificate_from(result.margin, reduction)
        if options.certify:
            certificate.require()
        result = replace(result, certificate=certificate)
    if task.controller is None:
        return result
    if task.interpolation == "cartesian_linear":
        corners = certify_linear_corners(
            task.controller, task.robot, task.checker(), result.waypoints, task.interpolator()
        )
    else:
        corners = certify_corners(
            task.controller,
            task.robot,
            task.checker(),
            result.waypoints,
            task.interpolation,
            task.joint_order,
        )
    velocities = waypoint_velocities(task.robot, task.interpolator(), result.waypoints, corners)
    return replace(result, corners=corners, waypoint_velocities=velocities)


def _plan(task: Task, options: PlannerOptions, progress: Callable[[str], None] | None) -> Plan:
    """:func:`plan` on a task whose camera already carries the uncertainty's border."""
    started = time.perf_counter()
    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    checker = task.checker()
    interpolator = task.interpolator()
    solutions = robot.ik_solutions(chain.flange_in_base_desired)
    candidates, trajectories = evaluate_candidates(
        task.q_initial, solutions, robot.limits, interpolator, checker, camera.fps
    )
    attempts: list[StrategyAttempt] = []
    if "direct" in options.strategies:
        chosen, margin, verification, clearance, candidates = _verified_choice(
            task, candidates, interpolator, checker, options
        )
        elapsed = time.perf_counter() - started
        if chosen is not None and margin is not None:
            attempts.append(StrategyAttempt("direct", "planned", "", elapsed))
            return Plan(
                task_name=task.name,
                interpolation=task.interpolation,
                waypoints=np.stack([task.q_initial, chosen.q]),
                trajectory=trajectories[chosen.index],
                candidates=candidates,
                chosen_index=chosen.index,
                visible=True,
                min_margin_px=margin.min_margin_px,
                object_in_base=chain.object_in_base,
                verification=verification,
                margin=margin,
                scene_clearance=clearance,
                strategy="direct",
                attempts=tuple(attempts),
                seed=options.seed,
                planning_time_s=elapsed,
            )
        in_limits = [c for c in candidates if c.within_limits]
        reason = "no_candidate_in_limits" if not in_limits else "all_candidates_lose_target"
        attempts.append(
            StrategyAttempt(
                "direct",
                reason,
                f"none of the {len(candidates)} IK solutions keeps the target in view "
                f"({len(in_limits)} within joint limits)",
                elapsed,
            )
        )
    later = [s for s in options.strategies if s != "direct"]
    if not options.use_waypoints or not later or not any(c.within_limits for c in candidates):
        _fail(candidates, attempts)
    edges = EdgeChecker(checker, interpolator, robot.limits, camera.fps, options.motion)
    deadline = clock() + options.time_budget_s  # compiling kernels is not searching
    for name in later:
        t0 = time.perf_counter()
        if clock() > deadline:
            attempts.append(StrategyAttempt(name, "time_budget_exhausted", "not started", 0.0))
            continue
        if progress is not None:
            last = attempts[-1] if attempts else None
            after = f" ({last.strategy}: {last.outcome})" if last else ""
            progress(f"trying {name}{after}, {deadline - clock():.1f} s of the budget left")
        try:
            if name == "sampling":
                result = sampling_plan(task, candidates, edges, options, deadline)
            else:
                result = ibvs_plan(task, candidates, edges, options, name == "constrained_ibvs")
            result = with_clearance(task, result)
        except NoVisiblePlanError as exc:
            attempts.append(StrategyAttempt(name, exc.reason, str(exc), time.perf_counter() - t0))
            if (
                isinstance(exc.partial, tuple)
                and exc.partial
                and isinstance(exc.partial[0], Candidate)
            ):
                candidates = exc.partial
            continue
        attempts.append(StrategyAttempt(name, "planned", "", time.perf_counter() - t0))
        sparser_possible = name != "sampling" and "sampling" in options.strategies
        if options.shorten and result.waypoint_count > 3 and sparser_possible:
            result, name = _sparser(task, candidates, edges, options, deadline, result, name)
            if name == "sampling":
                attempts.append(
                    StrategyAttempt("sampling", "planned", "a sparser plan (informed)", 0.0)
                )
        if options.shorten:
            result = optimised(task, result, edges, options, deadline)
        return replace(
            result,
            strategy=name,
            attempts=tuple(attempts),
            seed=options.seed,
            planning_time_s=time.perf_counter() - started,
        )
    _fail(candidates, attempts)


def _sparser(
    task: Task,
    candidates: tuple[Candidate, ...],
    edges: EdgeChecker,
    options: PlannerOptions,
    deadline: float,
    result: Plan,
    name: str,
) -> tuple[Plan, str]:
    """Look for a sparser plan than an IBVS strategy's (informed candidates only).

    Within the budget; whichever plan has fewer waypoints is kept.
    """
    try:
        other = sampling_plan(
            task, candidates, edges, options, deadline, rrt=False, fewer_than=result.waypoint_count
        )
    except NoVisiblePlanError:
        return result, name
    if other.waypoint_count < result.waypoint_count:
        return other, "sampling"
    return result, name


def _fail(candidates: tuple[Candidate, ...], attempts: list[StrategyAttempt]) -> NoReturn:
    tried = "; ".join(f"{a.strategy}: {a.outcome}" for a in attempts) or "nothing"
    last = attempts[-1] if attempts else None
    raise NoVisiblePlanError(
        f"no visible plan ({tried})" + (f"; {last.detail}" if last and last.detail else ""),
        reason=last.outcome if last else "no_strategy",
        partial=candidates
        if len(attempts) <= 1
        else {"candidates": candidates, "attempts": tuple(attempts)},
        received=[a.outcome for a in attempts],
        expected="a strategy that plans",
    )
