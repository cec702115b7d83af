"""``ssa-sim plot``: draw one figure of a recording to PNG, SVG or PDF (``ssa.viz.plots``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli._common import add_overwrite, open_recording_warned
from ssa.errors import InputError
from ssa.io.files import check_output_file

FIGURES = ("architecture", "cell", "map", "errors", "metrics", "tracks", "nees", "custody", "looks")
#: figures of search and track: only for a recording with the tracking topics
TRACKING = ("tracks", "nees", "custody", "looks")
_FLAGS = {"step": "--step", "cell": "--cell", "sensor": "--sensor", "sensor_id": "--sensor", "states": "--state",
          "frame": "--frame", "output": "--output"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plot",
        help="draw a figure of a recording (architecture, cell, map, errors, metrics; with tracking: tracks, "
        "nees, custody, looks)",
        description="Draw one figure of an ssa-sim recording: 'architecture' (grid, sensors, fields of "
        "regard, objects and tracks at --step, Wang (2011) Figure 5.11), 'cell' (P(X = k) and entropy over time "
        "for --cell, Figures 5.12-5.15), 'map' (a sensor's uncertainty map at --step, default the last), "
        "'errors' (missed / false / misclassified cells over time, Figure 5.4) or 'metrics' (J and "
        "c_obs over time). A run recorded with tracking (--set tracking.enabled=true) also has 'tracks' "
        "(position error of a few tracks with 3-sigma bounds), 'nees' (mean NEES of the confirmed tracks with "
        "its chi-square band), 'custody' (custody of every object over time) and 'looks' (search and track "
        "looks per sensor); the architecture figure then also draws the tracks and their 3-sigma ellipses. "
        "The output format follows the extension: .png, .svg or .pdf; a map can "
        "also be animated over the run as .gif (or .mp4 where ffmpeg is installed).",
    )
    p.add_argument("recording", metavar="FILE", help="ssa-sim recording (.mcap)")
    p.add_argument("--figure", required=True, choices=FIGURES, help="which figure")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="image file: .png, .svg or .pdf")
    p.add_argument("--step", type=int, metavar="N", help="step index (architecture: default 0; map: default the "
                   "last; negative counts from the end)")
    p.add_argument("--cell", type=int, metavar="C", help="cell index (required for --figure cell)")
    p.add_argument("--sensor", type=int, metavar="S", help="sensor id (map: default the first sensor; cell, "
                   "errors, metrics, tracks, nees, looks: only this sensor)")
    p.add_argument("--state", type=int, metavar="K", help="cell: plot only P(X = K) (default: every state, "
                   "the class of an object starting in the cell, else 0, drawn thick)")
    p.add_argument("--frame", choices=("fixed", "inertial"), default=None,
                   help="architecture: Earth-fixed (default) or inertial frame")
    p.add_argument("--sum", action="store_true", help="errors: sum the counts over the sensors")
    p.add_argument("--dpi", type=int, default=100, help="PNG resolution (default 100)")
    p.add_argument("--frames", type=int, metavar="N", help="map animation (-o OUT.gif, or OUT.mp4 with ffmpeg): "
                   "N steps evenly spaced over the run (default 60)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_overwrite(p)
    p.set_defaults(func=run)


def _input_error(exc: ValueError) -> InputError:
    """A library ValueError as an InputError naming the command-line flag."""
    msg = str(exc)
    head, sep, rest = msg.partition(":")
    flag = _FLAGS.get(head.strip())
    return InputError(f"{flag}:{rest}" if sep and flag else msg)


def run(args) -> int:
    from ssa.viz import plots

    out = Path(args.output)
    animate = out.suffix.lower() in (".gif", ".mp4")
    try:
        if animate:
            if args.figure != "map":
                raise InputError(f"--output: {args.output!r}: animations (.gif, .mp4) are for --figure map only")
            plots.animation_writer(out)
        else:
            plots.figure_format(args.output)  # as typed: Path("") would show as '.'
    except ValueError as exc:
        raise _input_error(exc) from None
    if args.frames is not None and not animate:
        raise InputError("--frames: only for an animated map (-o OUT.gif or OUT.mp4)")
    if args.frames is not None and args.frames < 1:
        raise InputError(f"--frames: {args.frames}; expected >= 1")
    check_output_file(out, "--output", writable=False, inputs=(args.recording,), overwrite=args.overwrite)
    if args.figure == "cell" and args.cell is None:
        raise InputError("--cell: required for --figure cell")
    if args.dpi < 10 or args.dpi > 1200:
        raise InputError(f"--dpi: {args.dpi}; expected 10..1200")
    unused = [f for f, v, ok in [("--cell", args.cell, {"cell"}), ("--state", args.state, {"cell"}),
                                 ("--sum", args.sum or None, {"errors"}),
                                 ("--step", args.step, {"architecture", "map"}),
                                 ("--frame", args.frame, {"architecture"}),
                                 ("--sensor", args.sensor, set(FIGURES) - {"custody"})]
              if v is not None and args.figure not in ok]
    if unused:
        raise InputError(f"{unused[0]}: does not apply to --figure {args.figure}")

    rec = open_recording_warned(args.recording)
    if args.figure in TRACKING:
        from ssa.replay.tracking import has_tracking

        if not has_tracking(rec):
            raise InputError(f"--figure {args.figure}: {args.recording} has no tracking topics (/ssa/measurements, "
                             "/ssa/tracks); record the run with --set tracking.enabled=true")
    if animate:
        return _animate(rec, args, out)
    kw = {}
    if args.figure == "architecture":
        kw["frame"] = args.frame or "fixed"
    if args.figure == "cell" and args.state is not None:
        kw["states"] = [args.state]
    if args.figure == "errors":
        kw["combine"] = args.sum
    try:
        fig = plots.render(rec, args.figure, step=args.step, cell=args.cell, sensor=args.sensor, **kw)
    except InputError:
        raise
    except ValueError as exc:
        raise _input_error(exc) from None
    plots.save_figure(fig, out, dpi=args.dpi)  # atomic: an existing file is only ever replaced whole
    if not args.quiet:
        print(f"wrote {out}")
    return 0


def _animate(rec, args, out: Path) -> int:
    import numpy as np

    from ssa.viz import plots

    if args.step is not None:
        raise InputError("--step: does not apply to an animation (use --frames)")
    n = min(rec.n_steps, 60 if args.frames is None else args.frames)
    if args.frames is not None and args.frames > rec.n_steps:
        print(f"ssa-sim: warning: --frames {args.frames}: the recording has {rec.n_steps} steps; one frame each",
              file=sys.stderr)
    steps = np.unique(np.linspace(0, rec.n_steps - 1, n).round().astype(int)).tolist()
    if args.sensor is None and not len(rec.sensor_ids):
        raise InputError(f"{args.recording}: the recording has no sensors: no map to animate")
    sensor = args.sensor if args.sensor is not None else int(rec.sensor_ids[0])
    try:
        frames = plots.animate_map(rec, sensor, out, steps=steps, dpi=min(args.dpi, 100))
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise _input_error(exc) from None
    if not args.quiet:
        print(f"wrote {out}: {frames} frames")
    return 0
