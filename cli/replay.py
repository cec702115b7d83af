"""``ssa-sim replay``: summarise a recording, or print/export one cell's time series and the metrics."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from ssa.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="summarise a recording; a cell's belief over time; CSV export",
        description="Read an ssa-sim MCAP recording. Without options: the run summary (scenario, status, "
        "steps, sensors at the last step, objects' first view and first correct decision). With --cell: "
        "that cell's P(X=0..K-1) and entropy per sensor over time (a compact table; --csv writes every step).",
    )
    p.add_argument("file", metavar="FILE", help="recording (.mcap) written by `ssa-sim run`")
    p.add_argument("--cell", type=int, metavar="C", help="cell index (ring * n_sectors + sector)")
    p.add_argument("--sensor", type=int, action="append", metavar="S",
                   help="sensor id for --cell (repeat for several; default: all)")
    p.add_argument("--csv", metavar="OUT", help="with --cell: write the cell's series at every step to OUT")
    p.add_argument("--every", type=int, metavar="N", help="with --cell: print every N-th step (default: ~25 rows)")
    p.add_argument("--changes", action="store_true", help="with --cell: print only the steps where it changed")
    p.add_argument("--metrics-csv", metavar="OUT", help="write every step's per-sensor metrics to OUT")
    p.add_argument("--check", action="store_true",
                   help="read the whole file first (every chunk's CRC, every indexed message): exit 2 if damaged")
    p.set_defaults(func=run)


def _check_options(args) -> None:
    if args.cell is None:
        for name, value in (("--sensor", args.sensor), ("--csv", args.csv), ("--every", args.every),
                            ("--changes", args.changes or None)):
            if value is not None:
                raise InputError(f"{name}: needs --cell C")
    if args.every is not None and args.every < 1:
        raise InputError(f"--every: {args.every}; expected a step interval >= 1")
    if args.every is not None and args.changes:
        raise InputError("--every: cannot be combined with --changes")


def _output(path: str | None, option: str) -> None:
    """Check a CSV output path before any work is done."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option}: {path!r} is a directory; expected a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option}: {path!r}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{option}: {path!r}: directory {str(parent)!r} is not writable")


def run(args) -> int:
    from ssa.replay import RecordingWarning, format_cell_series, format_summary, open_recording

    _check_options(args)
    _output(args.csv, "--csv")
    _output(args.metrics_csv, "--metrics-csv")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RecordingWarning)
        rec = open_recording(args.file)
    for w in caught:
        if issubclass(w.category, RecordingWarning):
            print(f"ssa-sim: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    with rec:
        if args.check:
            n = rec.verify()
            print(f"check: {len(rec._f.chunks)} chunks ({n / 1e6:.1f} MB uncompressed) and every indexed message "
                  "read without damage")
        if args.cell is None:
            print(format_summary(rec.summary()))
        else:
            series = rec.cell_series(args.cell, args.sensor)
            names = {s.id: s.name for s in rec.sensors}
            print(format_cell_series(series, names, every=args.every, changes=args.changes))
            if not args.csv:
                print("(--csv OUT writes every step)")
            if args.csv:
                series.to_csv(args.csv)
                print(f"cell series: {args.csv}")
        if args.metrics_csv:
            rec.metrics().to_csv(args.metrics_csv)
            print(f"metrics: {args.metrics_csv}")
    return 0
