"""``ssa-sim scenarios``: list the built-in scenarios; ``scenarios show NAME`` prints one."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios",
        help="list the built-in scenarios, or print one (`scenarios show NAME`)",
        description="List the built-in scenarios with one-line descriptions, or print the TOML text of "
        "one to start a scenario file from (`ssa-sim scenarios show sbss-paper > my.toml`).",
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.add_parser("list", help="list the built-in scenarios (the default)")
    show = actions.add_parser("show", help="print the TOML text of a built-in scenario")
    show.add_argument("name", help="built-in scenario name")
    p.set_defaults(func=run)


def run(args) -> int:
    from ssa.scenario import builtin_text
    from ssa.scenario.loading import builtin_summaries

    if args.action == "show":
        sys.stdout.write(builtin_text(args.name))
        return 0
    rows = builtin_summaries()
    width = max((len(name) for name, _ in rows), default=0)
    for name, description in rows:
        print(f"{name:<{width}}  {description}")
    return 0
