"""Pieces shared by the subcommand modules."""

from __future__ import annotations

import contextlib
import re
import sys
import warnings

from ssa.errors import InputError


def add_overwrite(parser) -> None:
    """The ``--overwrite`` flag of every command that writes files."""
    parser.add_argument("--overwrite", action="store_true",
                        help="replace output files that exist (default: refuse, exit 2)")


def open_recording_warned(path):
    """``ssa.replay.open_recording(path)``, its RecordingWarnings (a truncated file) shown as
    ``ssa-sim: warning:`` lines on stderr; other warnings passed on unchanged."""
    from ssa.replay import RecordingWarning, open_recording

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RecordingWarning)
        rec = open_recording(path)
    for w in caught:
        if issubclass(w.category, RecordingWarning):
            print(f"ssa-sim: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return rec


@contextlib.contextmanager
def as_flags(names: dict[str, str]):
    """Re-raise a library ``InputError`` that starts with one of its parameter names
    (``names``: parameter -> flag, e.g. ``{"runs": "--runs"}``) under the flag's name, so
    the user reads the option they typed; the library never names CLI flags itself."""
    try:
        yield
    except InputError as exc:
        text = str(exc)
        m = re.match(r"([A-Za-z_][\w]*)", text)
        if m and m.group(1) in names:
            raise InputError(names[m.group(1)] + text[m.end():]) from None
        raise


def add_set(p) -> None:
    """``--set PATH=VALUE`` (repeatable): a scenario value replaced at a dotted path."""
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override a scenario value, e.g. --set tracking.enabled=true or --set "
                   "'sensors[0].measurement.range_sigma_km=inf'; VALUE is read as TOML (a bare word as text); "
                   "repeatable")


def parse_sets(items) -> dict:
    """``["a.b=1", ...]`` -> ``{"a.b": 1, ...}``, each value read as a TOML value."""
    import tomllib

    from ssa.scenario.toml_read import read_toml_value

    out = {}
    for item in items:
        path, sep, text = item.partition("=")
        if not sep or not path.strip():
            raise InputError(f"--set: {item!r}: expected PATH=VALUE, e.g. tracking.enabled=true")
        try:
            value = read_toml_value(text.strip())
        except tomllib.TOMLDecodeError:
            value = text.strip()
        except ValueError as exc:  # a number out of float64's range
            raise InputError(f"--set: {item!r}: {exc}") from None
        out[path.strip()] = value
    return out


#: run's and montecarlo's flags that set a scenario value: flag -> (args attribute, the paths it sets)
FLAG_PATHS = {"--duration": ("duration", ("simulation.duration_s", "simulation.duration_sidereal_days")),
              "--step": ("step", ("simulation.step_s",)),
              "--seed": ("seed", ("simulation.seed",))}


def refuse_flag_and_set(sets: dict, args) -> None:
    """InputError if a flag of :data:`FLAG_PATHS` given in ``args`` also comes as a ``--set``
    of one of its paths: one of the two would be lost."""
    refuse_flag_and(args, {path: f"--set {path}={value!r}" for path, value in sets.items()}, "run")


def refuse_flag_and(args, given: dict, noun: str, skip: tuple[str, ...] = ()) -> None:
    """InputError if a flag of :data:`FLAG_PATHS` (but those in ``skip``) given in ``args``
    sets a scenario path that ``given`` (path -> how the user gave it, e.g. ``--sweep PATH``)
    sets too: one of the two would be lost. ``noun``: what the value belongs to (run, runs)."""
    from ssa.scenario.overrides import parse_path

    for flag, (attr, paths) in FLAG_PATHS.items():
        value = getattr(args, attr, None)
        if value is None or flag in skip:
            continue
        mine = [parse_path(p) for p in paths]
        for path, shown in given.items():
            if parse_path(path) in mine:
                raise InputError(f"{flag}: {value:g} and {shown} set the same value of the {noun}; give one of them")


def print_scenario_warnings(caught) -> None:
    """Print warnings recorded by ``warnings.catch_warnings(record=True)``: scenario warnings
    as ``ssa-sim: warning: ...`` lines on stderr, any other as Python would show it."""
    from ssa.scenario import ScenarioWarning

    for w in caught:
        if issubclass(w.category, ScenarioWarning):
            print(f"ssa-sim: warning: {w.message}", file=sys.stderr)
        else:  # not ours: shown as Python would
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
