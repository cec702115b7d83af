"""``ssa-sim report``: a self-contained HTML report of a recording (``ssa.viz.report``)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from cli._common import add_overwrite, open_recording_warned
from ssa.errors import InputError
from ssa.io.files import check_output_file


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="write a self-contained HTML report of a recording",
        description="Write DIR/index.html: a self-contained report of an ssa-sim recording (summary, "
        "per-sensor and per-object tables, architecture, metrics, errors, cell plots of each object's "
        "initial cell and every sensor's map at the last step; with tracking, a search-and-track section: "
        "looks, custody, track errors, NEES; images embedded, no external files).",
    )
    p.add_argument("recording", metavar="FILE", help="ssa-sim recording (.mcap)")
    p.add_argument("-o", "--output", metavar="DIR", help="directory to write index.html into "
                   "(created if missing; default: <FILE stem>-report)")
    p.add_argument("--dpi", type=int, default=90, help="image resolution (default 90)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_overwrite(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ssa.viz.report import write_report

    out = Path(args.output) if args.output else Path(f"{Path(args.recording).stem}-report")
    if out.exists() and not out.is_dir():
        raise InputError(f"--output: {str(out)!r} exists and is not a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"--output: {str(out)!r}: directory {str(parent)!r} does not exist")
    if out.is_dir():  # tried, so that an unwritable place fails before the figures are drawn
        check_output_file(out / "index.html", "--output", writable=True, overwrite=args.overwrite,
                          inputs=(args.recording,))
    elif not os.access(parent, os.W_OK):
        raise InputError(f"--output: {str(out)!r}: directory {str(parent)!r} is not writable")
    if args.dpi < 10 or args.dpi > 600:
        raise InputError(f"--dpi: {args.dpi}; expected 10..600")
    rec = open_recording_warned(args.recording)
    path = write_report(rec, out, dpi=args.dpi)
    if not args.quiet:
        print(f"report: {path}")
    return 0
