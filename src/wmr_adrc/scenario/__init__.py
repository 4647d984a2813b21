"""Scenario files (TOML), reading and writing, and the built-in scenarios."""

from wmr_adrc.scenario.io import (
    BUILTIN,
    builtin_path,
    load_scenario,
    read_scenario_table,
    read_toml,
    scenario_from_dict,
    scenario_to_toml,
    to_toml,
)
from wmr_adrc.scenario.references import REFERENCE_KINDS, build_reference
from wmr_adrc.settings import Gains, Initial, MetricsSpec, ObserverSpec, Scenario, scenario_to_dict

__all__ = [
    "BUILTIN",
    "REFERENCE_KINDS",
    "Gains",
    "Initial",
    "MetricsSpec",
    "ObserverSpec",
    "Scenario",
    "build_reference",
    "builtin_path",
    "load_scenario",
    "read_scenario_table",
    "read_toml",
    "scenario_from_dict",
    "scenario_to_dict",
    "scenario_to_toml",
    "to_toml",
]
