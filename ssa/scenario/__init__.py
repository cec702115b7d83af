"""Scenarios: the TOML schema, loading and validation, overrides, built-in scenarios.

>>> from ssa.scenario import load_scenario
>>> s = load_scenario("sbss-paper")          # a built-in name, or a path to a .toml file
>>> s.n_cells, len(s.sensors)
(120, 5)

This package is the schema only (one module per part of the file: ``simulation``,
``domain``, ``decision``, ``objects``, ``sensor_specs``, the top level in ``model``; limits in
``limits``); the runtime grid, prior, likelihoods and objects at the epoch are built by
``ssa.sim.factories``.

Errors are :class:`ScenarioError` (an ``ssa.errors.InputError``: the CLI exits 2) with
one line per problem: ``<field path>: <what is expected> (got <value>)``. See
``docs/scenario.md`` for the schema.
"""

from ssa.scenario._problems import Problem, ScenarioError, ScenarioWarning
from ssa.scenario.loading import (
    DEFAULT_BUILTIN,
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
)
from ssa.scenario.decision import Belief, Decision, Recording
from ssa.scenario.domain import Domain, Prior, PriorOverride
from ssa.scenario.model import Scenario, scenario_with, simulation_overrides, validate_data
from ssa.scenario.objects import LABEL_CODES, LABEL_NAMES, ObjectSpec, Population
from ssa.scenario.sensor_specs import GroundSensor, Likelihood, Region, SpaceSensor
from ssa.scenario.simulation import Simulation
from ssa.scenario.summary import describe

__all__ = [
    "Belief", "Decision", "Domain", "GroundSensor", "LABEL_CODES", "LABEL_NAMES", "Likelihood", "ObjectSpec",
    "Population", "Prior", "PriorOverride", "Problem", "Recording", "Region", "Scenario", "ScenarioError",
    "ScenarioWarning", "Simulation", "SpaceSensor", "DEFAULT_BUILTIN", "builtin_names", "builtin_text",
    "describe", "load_scenario", "parse_scenario", "scenario_with", "simulation_overrides", "validate_data",
]
