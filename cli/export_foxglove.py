"""``ssa-sim export-foxglove``: copy a recording and add Foxglove scene topics (``ssa.viz.foxglove``)."""

from __future__ import annotations

import argparse
import sys

from cli._common import add_overwrite


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export-foxglove",
        help="copy a recording with Foxglove scene topics added",
        description="Copy an ssa-sim recording (every original topic and metadata record) and add "
        "foxglove.SceneUpdate and foxglove.FrameTransforms topics: the Earth, GEO, the polar grid, "
        "fields of regard, sensors, objects and links in km (and, for a run recorded with tracking, each "
        "sensor's tracks with their 3-sigma position ellipses), with the inertial -> earth_fixed "
        "rotation, so Foxglove shows the run moving.",
    )
    p.add_argument("input", metavar="IN.mcap", help="ssa-sim recording")
    p.add_argument("output", metavar="OUT.mcap", help="file to write (an existing one is refused unless --overwrite)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_overwrite(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ssa.viz.foxglove import export_foxglove

    res = export_foxglove(args.input, args.output, overwrite=args.overwrite)
    if res.truncated:  # a warning, so shown under --quiet too (as the other readers show it)
        print(f"ssa-sim: warning: {args.input}: truncated recording (no summary or footer: a killed run?); "
              f"exported its {res.steps} complete steps", file=sys.stderr)
    if not args.quiet:
        extra = sum(res.foxglove_messages.values())
        print(f"wrote {res.path}: {res.copied_messages} original messages, {extra} Foxglove messages, "
              f"{res.steps} steps" + (" (input was truncated)" if res.truncated else ""))
    return 0
