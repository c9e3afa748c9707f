"""Planning: task, pose chain, candidates, virtual IBVS, waypoints, re-check, ``plan()``."""

from visway.planning.ibvs import IbvsOptions, IbvsResult, run_ibvs
from visway.planning.planner import PlannerOptions, plan
from visway.planning.posechain import PoseChain
from visway.planning.results import Candidate, IbvsSummary, Plan, Verification
from visway.planning.task import Task
from visway.planning.verify import verify_motion
from visway.planning.waypoints import WaypointOptions

__all__ = [
    "Candidate",
    "IbvsOptions",
    "IbvsResult",
    "IbvsSummary",
    "Plan",
    "PlannerOptions",
    "PoseChain",
    "Task",
    "Verification",
    "WaypointOptions",
    "plan",
    "run_ibvs",
    "verify_motion",
]
