"""File formats: scenario TOML files and ``visway.plan/1`` JSON plans."""

from visway.io.plan_file import PLAN_FORMAT, load_plan_file, plan_to_dict, write_plan
from visway.io.scenario import Scenario, load_scenario, parse_scenario

__all__ = [
    "PLAN_FORMAT",
    "Scenario",
    "load_plan_file",
    "load_scenario",
    "parse_scenario",
    "plan_to_dict",
    "write_plan",
]
