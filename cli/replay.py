"""``ssa-sim replay``: summarise a recording, or print/export one cell's time series and the metrics."""

from __future__ import annotations

import argparse

from cli._common import add_overwrite, as_flags, open_recording_warned
from ssa.errors import InputError
from ssa.io.files import check_output_file, same_file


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
    add_overwrite(p)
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


def _output(path: str | None, option: str, args) -> None:
    """Check a CSV output path before any work is done: never the recording being read."""
    if path is not None:
        check_output_file(path, option, suffixes=(".csv",), inputs=(args.file,), overwrite=args.overwrite)


def run(args) -> int:
    from ssa.replay import format_cell_series, format_summary

    _check_options(args)
    _output(args.csv, "--csv", args)
    _output(args.metrics_csv, "--metrics-csv", args)
    if args.csv is not None and args.metrics_csv is not None and same_file(args.csv, args.metrics_csv):
        raise InputError(f"--metrics-csv: {args.metrics_csv!r} is also the --csv file; expected another path")
    rec = open_recording_warned(args.file)
    with rec:
        if args.check:
            n = rec.verify()
            if rec.truncated:  # a check passes only for a complete file
                raise InputError(f"{args.file}: truncated (the run was killed): {rec.n_chunks} chunks read without "
                                 "damage, but the file has no summary or footer; not a complete recording")
            print(f"check: {rec.n_chunks} chunks ({n / 1e6:.1f} MB uncompressed) and every indexed message "
                  "read without damage")
        if args.cell is None:
            print(format_summary(rec.summary()))
            from ssa.replay.tracking import has_tracking, summary_lines

            if has_tracking(rec):
                print("\n" + "\n".join(summary_lines(rec)))
        else:
            with as_flags({"cell": "--cell", "sensor_id": "--sensor"}):
                series = rec.cell_series(args.cell, args.sensor)
            names = {s.id: s.name for s in rec.sensors}
            print(format_cell_series(series, names, every=args.every, changes=args.changes))
            if not args.csv:
                print("(--csv OUT writes every step)")
            if args.csv:
                series.to_csv(args.csv, overwrite=True)  # checked above, with --overwrite
                print(f"cell series: {args.csv}")
        if args.metrics_csv:
            rec.metrics().to_csv(args.metrics_csv, overwrite=True)  # checked above
            print(f"metrics: {args.metrics_csv}")
    return 0
