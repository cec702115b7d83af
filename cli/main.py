"""The ``ssa-sim`` command line.

One thin module per subcommand (``cli/<name>.py``), each with ``register(subparsers)``
that adds its parser and sets ``func`` to a ``run(args) -> int`` function calling one
library function. Errors map to exit codes here: 0 success, 2 bad input (a message,
never a traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ssa.errors import InputError

EXIT_OK = 0
EXIT_INPUT = 2
EXIT_INTERRUPTED = 130

#: subcommand modules, in the order ``--help`` lists them
COMMANDS = ["run", "validate", "scenarios", "study", "montecarlo", "replay", "plot", "report", "export_foxglove", "catalog"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"ssa-sim: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from ssa.version import __version__

    parser = _Parser(prog="ssa-sim", description="Space situational awareness simulator (Wang 2011).")
    parser.add_argument("-V", "--version", action="version", version=f"ssa-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"cli.{name}").register(sub)
    return parser


def _caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` was raised while handling a Ctrl-C (numpy's import, interrupted,
    raises an ImportError that says the installation is broken: it is not)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _terminated(signum, frame):  # noqa: ARG001
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one ``ssa-sim`` command; returns the exit code. Ctrl-C at any moment, imports
    included, gives 130 and one line, never a traceback; so does SIGTERM, which, like
    Ctrl-C, leaves no half-written output (``run`` and ``montecarlo`` finish their files)."""
    import signal
    import threading

    old = None
    if threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGTERM, _terminated)
    try:
        return _main_interruptible(argv)
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _main_interruptible(argv: list[str] | None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("ssa-sim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ImportError as exc:
        if _caused_by_interrupt(exc):
            print("ssa-sim: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        raise


def _split_set(argv: list[str]) -> str | None:
    """The error for ``--set PATH VALUE`` (a space where the '=' goes), or None. Checked before
    argparse, which would take VALUE for the scenario or report it as an unrecognised argument."""
    for i, a in enumerate(argv[:-1]):
        item = argv[i + 1]
        if a == "--set" and "=" not in item and not item.startswith("-"):
            after = argv[i + 2] if i + 2 < len(argv) else None
            hint = f"; write --set {item}={after} (one argument)" if after and not after.startswith("-") \
                else ", e.g. tracking.enabled=true"
            return f"--set: {item!r}: expected PATH=VALUE{hint}"
    return None


def _leaf(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The (sub)parser that read ``args``: followed through each subcommand chosen."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen = getattr(args, action.dest, None)
            if chosen in action.choices:
                return _leaf(action.choices[chosen], args)
    return parser


def _empty_argument(parser: argparse.ArgumentParser, args) -> str | None:
    """The error for a text argument given as '' or blanks, or None: no argument of ssa-sim
    means anything empty, and an empty path would silently fall back to a default or '.'."""
    for action in _leaf(parser, args)._actions:
        value = getattr(args, action.dest, None)
        if isinstance(value, str) and not value.strip() and value is not action.default:
            flag = max(action.option_strings, key=len) if action.option_strings else \
                (action.metavar if isinstance(action.metavar, str) else action.dest)
            return f"{flag}: {value!r} is empty; expected a value"
    return None


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    split = _split_set(list(sys.argv[1:] if argv is None else argv))
    if split is not None:
        print(f"ssa-sim: error: {split}", file=sys.stderr)
        return EXIT_INPUT
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_INPUT
    empty = _empty_argument(parser, args)
    if empty is not None:
        print(f"ssa-sim: error: {empty}", file=sys.stderr)
        return EXIT_INPUT
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"ssa-sim: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # output piped into `head` and closed early: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # a file that could not be written or read (disk full, quota, I/O error)
        if exc.filename is None:
            raise
        print(f"ssa-sim: error: {exc.filename}: {exc.strerror or exc}; nothing was written there", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    raise SystemExit(main())
