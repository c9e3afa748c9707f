"""Strategy 4: search the joint space for a visible motion, informed first, then RRT-Connect.

The states are the in-limit configurations that see the target (with the edge checker's
floor margin); an edge is the controller's own interpolation between two states. The
configurations that keep the target in view form a thin region of joint space, so a plain
uniform sampler rarely finds them. The search therefore starts with task-aware candidates:

1. **views**: the IK solutions (every branch, within the limits) of camera poses
   interpolated between the start and the goal view (position linear, rotation slerp), and
2. **near the straight moves**: Gaussian perturbations of points on the straight joint
   segment from the start to each goal solution;

tries each visible candidate as the single inserted waypoint, then a fewest-hops roadmap over
all of them; for a joint-by-joint controller, then rounds of single-joint moves inside each
joint's visible window (:mod:`visway.planning.rounds`, half of the time left); and only
then runs OMPL's bidirectional RRT (RRT-Connect) from the start towards all goal solutions
at once, for the rest of the time budget, with the edge checker as its motion validator.
OMPL 2.x's Python bindings cannot give RRT-Connect a custom state sampler, which is why the
informed candidates come first rather than inside it.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from visway._checks import integer_at_least, number_in_range
from visway.errors import VisWayError
from visway.geometry import inverse, slerp_rotation
from visway.planning.budget import clock
from visway.planning.edges import EdgeChecker
from visway.planning.rounds import rounds_search
from visway.planning.task import Task
from visway.typing import FloatArray

__all__ = ["SamplingOptions", "SearchResult", "sampling_search"]


@dataclass(frozen=True)
class SamplingOptions:
    """Settings of the joint-space search.

    Attributes:
        gaussian_samples: Candidates drawn near each straight start-to-goal move.
        gaussian_sigma_rad: Standard deviation of those perturbations [rad].
        view_steps: Camera views interpolated between the start and goal views.
        roadmap_nodes: Most candidates in the roadmap.
        rrt_range_rad: RRT-Connect's extension step [rad].
        optimise_time_s: Longest time spent moving the waypoints of a plan that needed more
            than ``optimise_above`` of them, to find one with fewer
            (:mod:`visway.planning.refine`) [s], and never past the planner's time budget;
            0 turns it off. The default is the default budget: the optimiser stops by itself
            when its descents fail (within about a second for a plan it cannot shorten), so
            the time goes to the long plans it keeps shortening.
        optimise_above: Plans with more inserted waypoints than this are optimised.
        rounds_width: States per layer of each tree of the joint-by-joint rounds search
            (:mod:`visway.planning.rounds`; ``joint_sequential`` only).
        rounds_depth: Rounds from the root of each of those trees (so at most
            ``2 * rounds_depth`` inserted waypoints); 0 turns the search off.
    """

    gaussian_samples: int = 60
    gaussian_sigma_rad: float = 0.35
    view_steps: int = 9
    roadmap_nodes: int = 60
    rrt_range_rad: float = 0.5
    optimise_time_s: float = 2.0
    optimise_above: int = 2
    rounds_width: int = 40
    rounds_depth: int = 3

    def __post_init__(self) -> None:
        integer_at_least(self.gaussian_samples, 0, "gaussian_samples")
        number_in_range(self.gaussian_sigma_rad, 1e-3, 3.0, "gaussian_sigma_rad", "rad")
        integer_at_least(self.view_steps, 0, "view_steps")
        integer_at_least(self.roadmap_nodes, 2, "roadmap_nodes")
        number_in_range(self.rrt_range_rad, 1e-3, 10.0, "rrt_range_rad", "rad")
        number_in_range(self.optimise_time_s, 0.0, 3600.0, "optimise_time_s", "s")
        integer_at_least(self.optimise_above, 0, "optimise_above")
        integer_at_least(self.rounds_width, 1, "rounds_width")
        integer_at_least(self.rounds_depth, 0, "rounds_depth")


class SearchResult(NamedTuple):
    """What the search found.

    Attributes:
        path: (K, n) states from the start to a goal solution [rad] whose motion was proven
            visible, or None.
        goal: Index (into the goals given) of the goal reached, or None.
        method: ``informed_waypoint``, ``informed_roadmap``, ``joint_rounds``,
            ``rrt_connect`` (``rrt_connect_unproven`` before its shortening) or ``none``.
        detail: What was tried (counts), for reports.
    """

    path: FloatArray | None
    goal: int | None
    method: str
    detail: str


def _view_candidates(task: Task, steps: int) -> FloatArray:
    robot = task.robot
    chain = task.pose_chain()
    start = robot.camera_pose(task.q_initial)
    goal = chain.camera_in_base_desired
    flange_of_camera = inverse(robot.camera_in_flange)
    out: list[FloatArray] = []
    for s in np.linspace(0.0, 1.0, steps + 2)[1:-1]:
        cam = np.eye(4)
        cam[:3, :3] = slerp_rotation(start[:3, :3], goal[:3, :3], float(s))
        cam[:3, 3] = (1.0 - s) * start[:3, 3] + s * goal[:3, 3]
        try:
            sols = robot.ik_solutions(cam @ flange_of_camera)
        except VisWayError:
            continue
        out.extend(sols)
    return np.array(out).reshape(-1, robot.dof)


def _gaussian_candidates(
    q0: FloatArray, goals: FloatArray, count: int, sigma: float, rng: np.random.Generator
) -> FloatArray:
    out = []
    for g in goals:
        s = rng.uniform(0.15, 0.85, count)[:, None]
        out.append(q0 + s * (g - q0) + rng.normal(0.0, sigma, (count, q0.shape[0])))
    return np.concatenate(out) if out else np.empty((0, q0.shape[0]))


def _one_waypoint(
    q0: FloatArray, goals: FloatArray, cands: FloatArray, edges: EdgeChecker, deadline: float
) -> tuple[FloatArray, int] | None:
    cost = [
        (float(np.linalg.norm(w - q0) + np.linalg.norm(g - w)), i, k)
        for i, w in enumerate(cands)
        for k, g in enumerate(goals)
    ]
    cost.sort()
    first: dict[int, bool] = {}
    for _, i, k in cost:
        if clock() > deadline:
            return None
        if i not in first:
            first[i] = edges.quick(q0, cands[i])
        if not first[i] or not edges.quick(cands[i], goals[k]):
            continue
        path = np.stack([q0, cands[i], goals[k]])
        if edges.proven_ok(path):
            return path, k
    return None


def _roadmap(
    q0: FloatArray, goals: FloatArray, cands: FloatArray, edges: EdgeChecker, deadline: float
) -> tuple[FloatArray, int] | None:
    nodes = np.concatenate([q0[None], cands, goals])
    n_goal = goals.shape[0]
    first_goal = nodes.shape[0] - n_goal
    known: dict[tuple[int, int], bool] = {}

    def linked(a: int, b: int) -> bool:
        key = (min(a, b), max(a, b))
        if key not in known:
            known[key] = edges.quick(nodes[key[0]], nodes[key[1]])
        return known[key]

    for _attempt in range(4):
        # Dijkstra on (hops, distance) from the start, edges tested lazily
        best: dict[int, tuple[int, float]] = {0: (0, 0.0)}
        prev: dict[int, int] = {}
        heap: list[tuple[int, float, int]] = [(0, 0.0, 0)]
        reached = None
        while heap:
            if clock() > deadline:
                return None
            hops, dist, a = heapq.heappop(heap)
            if (hops, dist) > best.get(a, (math.inf, math.inf)):
                continue
            if a >= first_goal:
                reached = a
                break
            for b in range(1, nodes.shape[0]):
                if b == a:
                    continue
                cand = (hops + 1, dist + float(np.linalg.norm(nodes[b] - nodes[a])))
                if cand < best.get(b, (math.inf, math.inf)) and linked(a, b):
                    best[b] = cand
                    prev[b] = a
                    heapq.heappush(heap, (*cand, b))
        if reached is None:
            return None
        chain = [reached]
        while chain[-1] != 0:
            chain.append(prev[chain[-1]])
        chain.reverse()
        path = nodes[chain]
        if edges.proven_ok(path):
            return path, reached - first_goal
        for a, b in itertools.pairwise(chain):  # drop the hops that fail the proof, search again
            if not edges.proven_ok(nodes[[a, b]]):
                known[(min(a, b), max(a, b))] = False
    return None


def _rrt_connect(
    q0: FloatArray,
    goals: FloatArray,
    edges: EdgeChecker,
    deadline: float,
    seed: int,
    step: float,
) -> tuple[FloatArray, int] | None:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    if deadline - clock() <= 0.0:
        return None
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    n = q0.shape[0]
    lim = edges.limits
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lim.lower[i]))
        bounds.setHigh(i, float(lim.upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    info = setup.getSpaceInformation()

    def as_q(state: Any) -> FloatArray:
        return np.array(state[0:n], dtype=np.float64)

    setup.setStateValidityChecker(lambda s: bool(edges.state_ok(as_q(s))))

    class Validator(ob.MotionValidator):  # type: ignore[misc]
        def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
            return bool(edges.quick(as_q(s1), as_q(s2)))

    validator = Validator(info)
    info.setMotionValidator(validator)
    start = space.allocState()
    start[0:n] = [float(x) for x in q0]
    setup.setStartState(start)
    goal_states = ob.GoalStates(info)
    for g in goals:
        state = space.allocState()
        state[0:n] = [float(x) for x in g]
        goal_states.addState(state)
    setup.setGoal(goal_states)
    planner = og.RRTConnect(info)
    planner.setRange(step)
    setup.setPlanner(planner)
    # the budget's clock, not OMPL's wall timer: a kernel compiled inside the search (the
    # edge checks' first call) does not spend it
    status = setup.solve(ob.PlannerTerminationCondition(lambda: clock() > deadline))
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION or not setup.haveExactSolutionPath():
        return None
    path = np.array([as_q(s) for s in setup.getSolutionPath().getStates()])
    goal = int(np.argmin(np.linalg.norm(goals - path[-1], axis=1)))
    path[-1] = goals[goal]
    return path, goal


def _halfway(deadline: float) -> float:
    """The :func:`~visway.planning.budget.clock` value halfway from now to ``deadline``."""
    now = clock()
    return now + 0.5 * max(deadline - now, 0.0)


def sampling_search(
    task: Task,
    goals: FloatArray,
    edges: EdgeChecker,
    deadline: float,
    seed: int,
    options: SamplingOptions | None = None,
    rrt: bool = True,
    fewer_than: int | None = None,
) -> SearchResult:
    """Search for a visible motion from the start to any of ``goals``.

    Args:
        task: The task.
        goals: (G, n) in-limit IK solutions of the goal [rad].
        edges: The task's edge checker.
        deadline: :func:`~visway.planning.budget.clock` value at which to stop.
        seed: Seed of every random draw (and of OMPL's generator): same seed, same result,
            unless the deadline cuts a run short.
        options: Search settings.
        rrt: Run RRT-Connect when the informed candidates fail (False: informed only).
        fewer_than: Only a path with fewer waypoints than this is of use (the joint-by-joint
            rounds look for no longer one).

    Returns:
        The result; ``path`` is None when nothing was found in time.
    """
    opts = options or SamplingOptions()
    rng = np.random.default_rng(seed)
    q0 = task.q_initial
    goals = np.atleast_2d(goals)
    if goals.shape[0] == 0:
        return SearchResult(None, None, "none", "no goal solution within the limits")
    cands = np.concatenate(
        [
            _view_candidates(task, opts.view_steps),
            _gaussian_candidates(q0, goals, opts.gaussian_samples, opts.gaussian_sigma_rad, rng),
        ]
    )
    cands = cands[edges.states_ok(cands)] if cands.shape[0] else cands
    detail = f"{cands.shape[0]} visible candidate states"
    found = _one_waypoint(q0, goals, cands, edges, deadline)
    if found is not None:
        return SearchResult(found[0], found[1], "informed_waypoint", detail)
    order = np.argsort(np.linalg.norm(cands - q0, axis=1) if cands.size else np.empty(0))
    found = _roadmap(q0, goals, cands[order[: opts.roadmap_nodes]], edges, deadline)
    if found is not None:
        return SearchResult(found[0], found[1], "informed_roadmap", detail)
    if edges.sequential_order is not None and opts.rounds_depth > 0:
        # half of what is left: RRT-Connect (or, looking for a sparser plan, the waypoint
        # optimiser of the plan in hand) still runs
        stop = _halfway(deadline)
        most = None if fewer_than is None else fewer_than - 3
        rounds = rounds_search(
            q0, goals, edges, stop, seed, opts.rounds_width, opts.rounds_depth, most
        )
        if rounds is not None:
            return SearchResult(rounds[0], rounds[1], "joint_rounds", detail)
        detail += "; joint-by-joint rounds found no path"
    if not rrt:
        return SearchResult(None, None, "none", detail + "; RRT-Connect not run")
    found = _rrt_connect(q0, goals, edges, deadline, seed, opts.rrt_range_rad)
    if found is not None and edges.proven_ok(found[0]):
        return SearchResult(found[0], found[1], "rrt_connect", detail)
    if found is not None:
        return SearchResult(found[0], found[1], "rrt_connect_unproven", detail)
    return SearchResult(None, None, "none", detail + "; RRT-Connect found no path in time")
