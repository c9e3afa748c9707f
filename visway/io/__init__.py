"""File formats: scenario TOML, ``visway.plan/1`` JSON plans, and the plan re-check."""

from visway.io.plan_check import CheckResult, check_plan
from visway.io.plan_file import PLAN_FORMAT, PlanDocument, load_plan_file, plan_to_dict, write_plan
from visway.io.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario, parse_scenario

__all__ = [
    "BUILTIN_SCENARIOS",
    "PLAN_FORMAT",
    "CheckResult",
    "PlanDocument",
    "Scenario",
    "check_plan",
    "load_plan_file",
    "load_scenario",
    "parse_scenario",
    "plan_to_dict",
    "write_plan",
]
