"""Scenarios: the TOML schema, loading and validation, overrides, built-in scenarios.

>>> from ssa.scenario import load_scenario
>>> s = load_scenario("sbss-paper")          # a built-in name, or a path to a .toml file
>>> s.n_cells, len(s.sensors)
(120, 5)

Errors are :class:`ScenarioError` (an ``ssa.errors.InputError``: the CLI exits 2) with
one line per problem: ``<field path>: <what is expected> (got <value>)``. See
``docs/scenario.md`` for the schema.
"""

from ssa.scenario._problems import Problem, ScenarioError
from ssa.scenario.loading import (
    DEFAULT_BUILTIN,
    ScenarioWarning,
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
    validate_data,
)
from ssa.scenario.model import (
    Belief,
    Decision,
    Domain,
    GroundSensor,
    Likelihood,
    ObjectSpec,
    Population,
    Prior,
    PriorOverride,
    Recording,
    Region,
    Scenario,
    Simulation,
    SpaceSensor,
    error_model_likelihood,
)
from ssa.scenario.objects import ObjectsAtEpoch, objects_at_epoch
from ssa.scenario.overrides import scenario_with
from ssa.scenario.summary import describe

__all__ = [
    "Belief", "Decision", "Domain", "GroundSensor", "Likelihood", "ObjectSpec", "ObjectsAtEpoch",
    "Population", "Prior", "PriorOverride", "Problem", "Recording", "Region", "Scenario", "ScenarioError",
    "ScenarioWarning", "Simulation", "SpaceSensor", "DEFAULT_BUILTIN", "builtin_names", "builtin_text",
    "describe", "error_model_likelihood", "load_scenario", "objects_at_epoch", "parse_scenario",
    "scenario_with", "validate_data",
]
