"""``ssa-sim montecarlo``: R runs of a scenario per sweep point, in parallel; tables and a plot.

Calls :func:`ssa.study.plan_study` and :func:`ssa.study.run_plan`. Exit codes: 0 all
runs finished; 2 bad input (nothing is run or written); 3 the study finished but some
runs failed (their rows, with random seed and error, are in the outputs and listed on stderr);
130 interrupted by Ctrl-C or SIGTERM (the outputs are written with the finished runs'
rows; the others have status "not run").
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import warnings
from pathlib import Path

from cli._common import (add_overwrite, add_set, as_flags, parse_sets, print_scenario_warnings, refuse_flag_and,
                         refuse_flag_and_set)
from ssa.errors import InputError
from ssa.io.files import check_output_file

EXIT_RUNS_FAILED = 3
EXIT_INTERRUPTED = 130  # as cli.main gives for Ctrl-C
DEFAULT_METRICS = ("missed", "false", "misclassified", "observations")
PLOT_FORMATS = (".png", ".pdf", ".svg")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo runs and parameter sweeps of a scenario",
        description="Run a scenario R times per sweep point (seeds from one master seed), on a local process "
        "pool (default: all cores), a Dask cluster or in this process; print per-point means with 95% "
        "intervals and write the per-run table. See docs/montecarlo.md.",
        epilog="Exit status: 0 ok; 2 bad input (nothing run or written); 3 some runs failed (the study "
        "finished the rest; failed rows carry status=failed, the random seed and the error); 130 interrupted "
        "(Ctrl-C or SIGTERM: the outputs hold the finished runs, the others with status \"not run\").",
    )
    p.add_argument("scenario", help="scenario TOML file or built-in name (see `ssa-sim scenarios`)")
    p.add_argument("--runs", "-n", type=int, required=True, metavar="R", help="runs per sweep point")
    p.add_argument("--sweep", action="append", default=[], metavar="PATH=V1,V2,...",
                   help="sweep a scenario field by dotted path (repeat for a cartesian product), e.g. "
                   "decision.gamma=0.01,0.05 or sensors[0].field_of_regard.range_km=1e4,2e4 or sensors.count=2,3,5 "
                   "(keep the first n sensors)")
    eng = p.add_argument_group("engine (at most one; default: a process pool on all cores)")
    eng.add_argument("--workers", "-j", type=int, metavar="K", help="local process pool with K workers")
    eng.add_argument("--scheduler", metavar="ADDR", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    eng.add_argument("--dask-local", type=int, metavar="N", help="a Dask LocalCluster of N worker processes on 127.0.0.1")
    eng.add_argument("--serial", action="store_true", help="run in this process, one run after another")
    eng.add_argument("--connect-timeout", type=float, default=30.0, metavar="S",
                     help="with --scheduler: seconds to wait for the scheduler and a first worker (default 30)")
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s [s]")
    p.add_argument("--step", type=float, metavar="S", help="override simulation.step_s [s]")
    p.add_argument("--seed", type=int, metavar="N", help="master random seed (default: the scenario's simulation.seed)")
    p.add_argument("--independent-seeds", action="store_true",
                   help="a different random seed for every (point, run) instead of the same R seeds at every point")
    p.add_argument("-o", "--output", metavar="FILE", help="per-run table: .csv, or .parquet (needs pyarrow)")
    p.add_argument("--summary", metavar="FILE", help="per-point aggregates (mean, std, interval): .csv or .parquet")
    p.add_argument("--series", metavar="FILE", help="J(t) per run in long format: .csv or .parquet")
    p.add_argument("--series-points", type=int, default=200, metavar="N", help="samples of J(t) per run (default 200)")
    p.add_argument("--plot", metavar="OUT.png", help="plot the metrics against the first swept parameter (png/pdf/svg)")
    p.add_argument("--plot-x", metavar="PATH", help="swept parameter on the plot's x axis (default: the first sweep)")
    p.add_argument("--metric", action="append", default=None, metavar="NAME",
                   help=f"metric to print and plot (repeatable; default {', '.join(DEFAULT_METRICS)})")
    p.add_argument("--ci", choices=("t", "bootstrap"), default="t", help="95%% interval of the mean: t (default), each metric's by its kind (Student t; Poisson for "
                   "counts of errors, Wilson for 0/1 outcomes, clipped t for shares and numbers of objects: "
                   "docs/montecarlo.md); bootstrap, the percentile bootstrap for every metric")
    add_set(p)  # applied before the sweeps, to every point
    p.add_argument("--record-dir", metavar="DIR", help="write every run's MCAP recording into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_overwrite(p)
    p.set_defaults(func=run)


def _out_path(flag: str, value: str | None, suffixes: tuple[str, ...], overwrite: bool) -> Path | None:
    if value is None:
        return None
    path = check_output_file(value, flag, suffixes=suffixes, overwrite=overwrite)
    if path.suffix.lower() == ".parquet":
        from ssa.study.table import parquet_modules

        try:
            parquet_modules()
        except ImportError as exc:
            raise InputError(f"{flag}: {value!r}: {exc}") from None
    return path


def format_aggregate(agg, sweep_paths: list[str], metrics: list[str]) -> str:
    """Markdown table: one row per point, each metric as ``mean [lo, hi]`` (the 95 % interval
    of :meth:`ssa.study.StudyResult.aggregate`), `` (n=K)`` when only K runs define it."""
    from ssa.io.text import format_number, format_table

    head = ["point", *sweep_paths, "runs", "failed", *metrics]
    rows = []
    for i in range(len(agg)):
        cells = [str(agg["point"][i]), *(str(agg[p][i]) for p in sweep_paths), str(agg["runs"][i]), str(agg["failed"][i])]
        for m in metrics:
            mean, lo, hi = agg[f"{m}_mean"][i], agg[f"{m}_lo"][i], agg[f"{m}_hi"][i]
            n = int(agg[f"{m}_n"][i])
            text = format_number(mean) + (f" [{format_number(lo)}, {format_number(hi)}]" if math.isfinite(lo) else "")
            if n < agg["runs"][i] - agg["failed"][i]:
                text += f" (n={n})"
            cells.append(text)
        rows.append(cells)
    return format_table(head, rows, style="markdown")


def _run_interruptible(plan, engine, progress: bool):
    """(result, interrupted): :func:`ssa.study.run_plan` with SIGTERM treated as Ctrl-C; an
    interruption gives the result of the runs that finished."""
    from ssa.study import StudyInterrupted, run_plan

    old = signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        return run_plan(plan, engine, progress=progress), False
    except StudyInterrupted as exc:
        return exc.result, True
    finally:
        signal.signal(signal.SIGTERM, old)


#: library parameter -> the flag that sets it (the library's errors name its parameters)
FLAGS = {"runs": "--runs", "master_seed": "--seed", "record_dir": "--record-dir", "sweep": "--sweep",
         "scheduler": "--scheduler", "address": "--scheduler", "workers": "--workers",
         "connect_timeout_s": "--connect-timeout"}


def make_engine(workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                serial: bool = False, connect_timeout_s: float = 30.0):
    """The engine of ``--workers K | --scheduler ADDR | --dask-local N | --serial``
    (at most one; none: a process pool on all cores)."""
    from ssa.study import Engine

    given = [f for f, v in (("--workers", workers), ("--scheduler", scheduler), ("--dask-local", dask_local),
                            ("--serial", serial or None)) if v is not None]
    if len(given) > 1:
        raise InputError(f"{given[0]} and {given[1]}: give at most one of --workers, --scheduler, --dask-local, "
                         "--serial")
    with as_flags({**FLAGS, "workers": given[0] if given else "--workers"}):
        if serial:
            return Engine.serial()
        if scheduler is not None:
            return Engine.dask(scheduler, connect_timeout_s)
        if dask_local is not None:
            return Engine.dask_local(dask_local)
        return Engine.process(workers)


def _swept_paths(sweeps: list[str]) -> dict[tuple, str]:
    """The parsed path of each ``--sweep PATH=...`` -> PATH as typed (unreadable ones left to the planner)."""
    from ssa.scenario.overrides import parse_path

    out = {}
    for text in sweeps:
        path = text.partition("=")[0].strip()
        try:
            out[tuple(parse_path(path))] = path
        except InputError:
            pass
    return out


def run(args) -> int:
    from ssa.scenario import ScenarioWarning, load_scenario, simulation_overrides
    from ssa.scenario.overrides import parse_path
    from ssa.study import plan_study, plot_metric

    if args.runs < 1:
        raise InputError(f"--runs must be a positive integer; got {args.runs}")
    if args.seed is not None and args.seed < 0:
        raise InputError(f"--seed must be >= 0; got {args.seed}")
    if args.series_points < 1:
        raise InputError(f"--series-points must be a positive integer; got {args.series_points}")
    engine = make_engine(workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local,
                         serial=args.serial, connect_timeout_s=args.connect_timeout)
    if engine.kind == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            flag = "--scheduler" if args.scheduler else "--dask-local"
            raise InputError(f"{flag}: needs the Dask 'distributed' package (pip install 'ssa-sim[dask]' or "
                             "pip install distributed)") from None
    outputs = {
        "--output": _out_path("--output", args.output, (".csv", ".parquet"), args.overwrite),
        "--summary": _out_path("--summary", args.summary, (".csv", ".parquet"), args.overwrite),
        "--series": _out_path("--series", args.series, (".csv", ".parquet"), args.overwrite),
        "--plot": _out_path("--plot", args.plot, PLOT_FORMATS, args.overwrite),
    }
    given = {flag: p.resolve() for flag, p in outputs.items() if p is not None}
    if len(set(given.values())) != len(given):
        raise InputError(f"{', '.join(given)}: output files must be distinct")

    with warnings.catch_warnings(record=True) as caught:  # the scenario's and each sweep point's, as run prints them
        warnings.simplefilter("always", ScenarioWarning)
        sets = parse_sets(args.set)
        refuse_flag_and_set(sets, args)
        swept = _swept_paths(args.sweep)
        refuse_flag_and(args, {path: f"--sweep {path}" for path in swept.values()}, "runs",
                        skip=("--seed",))  # montecarlo's --seed is the master seed, not simulation.seed
        for path in sets:
            key = tuple(parse_path(path))
            if key in swept:
                raise InputError(f"--set {path}: also swept by --sweep {swept[key]}; give one of them")
        scenario = load_scenario(args.scenario, {**sets, **simulation_overrides(args.duration, args.step)})
        with as_flags(FLAGS):
            plan = plan_study(scenario, args.runs, args.sweep, master_seed=args.seed,
                              common_seeds=not args.independent_seeds, record_dir=args.record_dir,
                              overwrite=args.overwrite, series_points=args.series_points if args.series else 0)
    print_scenario_warnings(caught)
    metrics = args.metric or list(DEFAULT_METRICS)
    unknown = [m for m in metrics if m not in plan.columns]
    if unknown:
        raise InputError(f"--metric {unknown[0]!r}: unknown metric; expected one of {', '.join(plan.columns)}")
    plot_x = args.plot_x
    if plot_x is not None and plot_x not in plan.sweep_paths:
        raise InputError(f"--plot-x {plot_x!r}: not a swept path; expected one of {plan.sweep_paths or '(no sweeps)'}")
    if plot_x is None and plan.sweep_paths:
        plot_x = plan.sweep_paths[0]

    progress = not args.quiet and sys.stderr.isatty()
    print(f"{plan.scenario_name}: {plan.n_points} point(s) x {plan.runs} run(s) = {len(plan.tasks)} runs, "
          f"master random seed {plan.master_seed}, on {engine.describe(len(plan.tasks))}", file=sys.stderr)
    if engine.address:
        print(f"connecting to the Dask scheduler at {engine.address} (up to {engine.connect_timeout_s:g} s; "
              "--connect-timeout S)", file=sys.stderr)
    with as_flags(FLAGS):
        res, interrupted = _run_interruptible(plan, engine, progress)
    agg = res.aggregate(method=args.ci)

    if outputs["--output"] is not None:
        res.table.write(outputs["--output"], overwrite=True)  # checked above
    if outputs["--summary"] is not None:
        agg.write(outputs["--summary"], overwrite=True)
    if outputs["--series"] is not None and res.series is not None:
        res.series.write(outputs["--series"], overwrite=True)
    if outputs["--plot"] is not None:
        plot_metric(agg, metrics, plot_x, outputs["--plot"], title=f"{plan.scenario_name}",
                    level_label="95 % interval" + (" (bootstrap)" if args.ci == "bootstrap" else " (by metric kind)"),
                    overwrite=True)
    for flag, path in outputs.items():
        if path is not None:
            print(f"wrote {path}", file=sys.stderr)

    print(format_aggregate(agg, plan.sweep_paths, metrics))
    ov = {} if interrupted else res.overhead()
    if ov:
        print(f"\n{ov['runs']} runs in {ov['wall_s']:.1f} s wall on {ov['workers']} worker(s); "
              f"mean simulate time {ov['simulate_mean_s']:.2f} s per run")
    if res.n_failed:
        f = res.failed
        print(f"ssa-sim: {res.n_failed} of {len(res.table)} runs failed:", file=sys.stderr)
        for i in range(len(f)):
            sweep = ", ".join(f"{p}={f[p][i]}" for p in plan.sweep_paths)
            print(f"  point {f['point'][i]} run {f['run'][i]} random seed {f['seed'][i]}" + (f" ({sweep})" if sweep else "")
                  + f": {f['error'][i]}", file=sys.stderr)
    if interrupted:
        print(f"ssa-sim: interrupted after {res.n_finished} of {len(res.table)} runs; the outputs hold the "
              f"finished runs, the other {len(res.table) - res.n_finished} with status \"not run\"", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_RUNS_FAILED if res.n_failed else 0
