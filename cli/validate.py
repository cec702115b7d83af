"""``ssa-sim validate``: check a scenario (file or built-in name) and print a short summary."""

from __future__ import annotations

import argparse
import warnings

from cli._common import add_set, parse_sets, print_scenario_warnings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate",
        help="check a scenario file and print a summary",
        description="Read and validate a scenario (a TOML file or a built-in name) and print a short "
        "summary. Exit 0 if valid; exit 2 with one line per problem otherwise.",
    )
    p.add_argument("scenario", help="scenario TOML file or built-in name (see `ssa-sim scenarios`)")
    add_set(p)  # the overrides `run --set` would apply, checked without running
    p.set_defaults(func=run)


def run(args) -> int:
    from ssa.scenario import ScenarioWarning, describe, load_scenario

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        scenario = load_scenario(args.scenario, parse_sets(args.set))
    print(describe(scenario))
    print_scenario_warnings(caught)
    return 0
