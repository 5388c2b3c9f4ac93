"""Scenario files: the validated schema and loader (``schema``), the shipped TOML files
(``shipped/``)."""

from mission.scenario.schema import (
    SCENARIO_DIR,
    Scenario,
    ScenarioError,
    StrategySpec,
    find_scenario,
    list_scenarios,
    load_scenario,
    scenario_from_dict,
)

__all__ = [
    "SCENARIO_DIR",
    "Scenario",
    "ScenarioError",
    "StrategySpec",
    "find_scenario",
    "list_scenarios",
    "load_scenario",
    "scenario_from_dict",
]
