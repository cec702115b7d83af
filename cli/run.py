"""``ssa-sim run``: simulate a scenario and record every step to MCAP."""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
import threading
import warnings
from pathlib import Path

from cli._common import add_overwrite, add_set, parse_sets, refuse_flag_and_set
from ssa.errors import InputError, ModelError
from ssa.io.files import check_output_file

DEFAULT_SCENARIO = "sbss-paper"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate a scenario and record it to MCAP",
        description="Simulate a scenario (a TOML file or a built-in name; default sbss-paper) and "
        "record every step to an MCAP file.",
    )
    p.add_argument("scenario", nargs="?", help="scenario TOML file or built-in name (default: sbss-paper)")
    p.add_argument("--builtin", metavar="NAME", help="built-in scenario name (see `ssa-sim scenarios`)")
    p.add_argument("-o", "--output", metavar="FILE.mcap",
                   help="recording path (default: <scenario file stem or built-in name>.mcap)")
    p.add_argument("--seed", type=int, help="override simulation.seed")
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s [s]")
    p.add_argument("--step", type=float, metavar="S", help="override simulation.step_s [s]")
    p.add_argument("--no-record", action="store_true", help="run without writing a recording")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    add_set(p)
    add_overwrite(p)
    p.set_defaults(func=run)


class _StopFlag:
    """Set by SIGINT/SIGTERM so the loop finishes the current step and the file is closed cleanly."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None

    def __call__(self) -> bool:
        return self.event.is_set()

    def handler(self, signum, frame) -> None:  # noqa: ARG002
        self.signal = signum
        self.event.set()


def default_output(source: str) -> Path:
    """``<stem>.mcap`` in the working directory: the scenario file's stem, or the built-in name."""
    return Path(f"{Path(source).stem if Path(source).suffix.lower() == '.toml' else source}.mcap")


def _output_path(args, source: str) -> Path | None:
    if args.no_record:
        if args.output is not None:
            raise InputError("--output: cannot be combined with --no-record")
        return None
    if args.output is not None and Path(args.output).suffix != ".mcap":  # case-sensitive, as recordings are named
        raise InputError(f"--output: {args.output!r}: expected a file name ending in .mcap")
    path = Path(args.output) if args.output is not None else default_output(source)
    return check_output_file(path, "--output", overwrite=args.overwrite, inputs=(source,))


def run(args) -> int:
    from ssa.sim.build import build_world
    from ssa.sim.run import record_world
    from ssa.scenario import load_scenario, simulation_overrides
    from ssa.sim.loop import simulate
    from ssa.sim.summary import format_summary

    if args.scenario and args.builtin:
        raise InputError("scenario: give either a scenario file/name or --builtin NAME, not both")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        source = args.builtin or args.scenario or DEFAULT_SCENARIO
        sets = parse_sets(args.set)
        refuse_flag_and_set(sets, args)
        scenario = load_scenario(source, {**sets, **simulation_overrides(args.duration, args.step, args.seed)})
    for w in caught:
        print(f"ssa-sim: warning: {w.message}", file=sys.stderr)
    command_line = shlex.join(["ssa-sim", *sys.argv[1:]]) if sys.argv and sys.argv[0] else "ssa-sim run"
    world, run_info = build_world(scenario, command_line=command_line)
    path = _output_path(args, source)

    stop = _StopFlag()
    old = {sig: signal.signal(sig, stop.handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    progress = not args.quiet and sys.stderr.isatty()
    existed = path is not None and path.exists()
    try:
        if path is None:
            result = simulate(world, progress=progress, should_stop=stop)
        else:
            result = record_world(world, run_info, path, progress=progress, should_stop=stop)
    except Exception as exc:
        kept = "" if path is None else (f"; the existing {str(path)!r} is untouched" if existed
                                        else "; no recording written")
        if isinstance(exc, ModelError):  # the scenario's model, not the disk: exit 2 with where and why
            raise ModelError(f"run stopped: {exc}{kept}") from None
        if path is not None and isinstance(exc, (OSError, InputError)):  # disk full, quota, I/O error
            reason = getattr(exc, "strerror", None) or str(exc)
            raise InputError(f"--output: {str(path)!r} could not be written ({reason}){kept}") from None
        print(f"ssa-sim: error: run failed ({type(exc).__name__}: {exc}){kept}", file=sys.stderr)
        if isinstance(exc, MemoryError):
            return 1
        raise
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)

    if not args.quiet:
        print(format_summary(world, result))
        if path is not None:
            print(f"recording: {path}")
    if result.interrupted:
        print(f"ssa-sim: interrupted after {result.n_steps} of {world.n_steps} steps"
              + (f"; recording kept at {path}" if path else ""), file=sys.stderr)
        return 130
    return 0
