"""Reading scenarios: TOML text -> validated :class:`Scenario`; the built-in scenarios."""

from __future__ import annotations

import os
import sys
import tomllib
import warnings
from importlib import resources
from pathlib import Path
from collections.abc import Mapping
from typing import Any

from ssa.errors import InputError
from ssa.scenario._problems import ScenarioError, ScenarioWarning
from ssa.scenario.limits import MAX_FILE_BYTES, MAX_NESTING, format_bytes
from ssa.scenario.model import Scenario, overridden, override_warnings, validate_data
from ssa.scenario.toml_read import NumberRangeError, line_of, read_toml

DEFAULT_BUILTIN = "sbss-paper"


def _builtin_dir():
    return resources.files("ssa.data") / "scenarios"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (``data/scenarios/<name>.toml``), sorted."""
    return sorted(p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """TOML text of a built-in scenario; unknown name -> ScenarioError listing the available ones."""
    names = builtin_names()
    if name not in names:
        raise ScenarioError(f"unknown built-in scenario {name!r}; available: {', '.join(names)}")
    return (_builtin_dir() / f"{name}.toml").read_text(encoding="utf-8")


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text. Emits a ScenarioWarning per ``Scenario.warnings``."""
    scenario = _parse(text, source)
    level = _caller_level()
    for message in scenario.warnings:
        warnings.warn(ScenarioWarning(f"scenario {source}: {message}"), stacklevel=level)
    return scenario


def _parse(text: str, source: str) -> Scenario:
    if text.startswith("\ufeff"):
        raise ScenarioError(f"invalid scenario {source}: the text starts with a UTF-8 byte order mark (BOM, "
                            "bytes EF BB BF), which TOML does not allow; save the file as UTF-8 without a BOM")
    try:
        data = read_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"invalid scenario {source}: TOML syntax error: {exc}") from None
    except NumberRangeError as exc:
        n = line_of(text, exc.literal)
        raise ScenarioError(f"invalid scenario {source}: {exc}" + (f" (line {n})" if n else "")) from None
    except RecursionError:
        raise ScenarioError(f"invalid scenario {source}: arrays or inline tables nested too deeply for the TOML "
                            f"reader{_deep_line(text)} (a scenario needs at most 5 levels)") from None
    scenario = validate_data(data, source)
    scenario._source_text = text
    return scenario


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside ssa.scenario that led here, so that a
    warning names the user's line (``load_scenario(...)``), not this package's."""
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE_DIR):
        frame, level = frame.f_back, level + 1
    return level


_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def _deep_line(text: str) -> str:
    """' (at line N)' for the first line whose brackets go deeper than MAX_NESTING, else ''.

    A rough scan (strings in double or single quotes and comments skipped), used only to
    point at the place in an error message.
    """
    depth, quote = 0, None
    for number, line in enumerate(text.splitlines(), start=1):
        i = 0
        while i < len(line):
            c = line[i]
            if quote:
                if c == "\\" and quote == '"':
                    i += 1
                elif c == quote:
                    quote = None
            elif c in "\"'":
                quote = c
            elif c == "#":
                break
            elif c in "[{":
                depth += 1
                if depth > MAX_NESTING:
                    return f" (at line {number})"
            elif c in "]}":
                depth = max(depth - 1, 0)
            i += 1
    return ""


def _looks_like_path(s: str) -> bool:
    return s.endswith(".toml") or os.sep in s or (os.altsep is not None and os.altsep in s)


def load_scenario(path_or_name: str | os.PathLike, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load a scenario from an existing file path, else a built-in name (``sbss-paper``, ...).

    ``overrides``: dotted-path values (as :func:`ssa.scenario.scenario_with`) applied before
    any ScenarioWarning is emitted, so that only the warnings of the scenario that results
    are given (a catalog the overrides remove warns of nothing).
    Raises ScenarioError (an InputError) for a missing/unreadable file, a TOML syntax
    error (with line and column), an unknown built-in name, or an invalid scenario.
    """
    text, source = _read(path_or_name)
    scenario = _parse(text, source)
    texts = [f"scenario {source}: {m}" for m in scenario.warnings]
    if overrides:
        out, shown = overridden(scenario, overrides)
        own, added = override_warnings(scenario, out, shown)
        texts, scenario = own + added, out  # the file's own first, as without overrides
    level = _caller_level()
    for text in texts:
        warnings.warn(ScenarioWarning(text), stacklevel=level)
    return scenario


def as_scenario(scenario, *, also: tuple[type, ...] = (), also_text: str = ""):
    """``scenario`` itself if a :class:`Scenario` (or one of the ``also`` types), else loaded
    from a file path or built-in name (:func:`load_scenario`); anything else is an
    InputError naming ``scenario`` and what is accepted (``also_text`` naming ``also``)."""
    if isinstance(scenario, (Scenario, *also)):
        return scenario
    if isinstance(scenario, (str, os.PathLike)):
        return load_scenario(scenario)
    import reprlib

    accepted = "a Scenario, a scenario file path, a built-in name" + (f" or {also_text}" if also_text else "")
    raise InputError(f"scenario: {reprlib.repr(scenario)} ({type(scenario).__name__}); expected {accepted}")


def _read(path_or_name) -> tuple[str, str]:
    """(TOML text, source label) of a scenario file path or built-in name."""
    is_path_obj = isinstance(path_or_name, os.PathLike)
    text_arg = os.fspath(path_or_name)
    if not isinstance(text_arg, str):
        raise ScenarioError(f"scenario: expected a file path or built-in name (got {path_or_name!r})")
    path = Path(text_arg)
    if path.is_file():
        try:
            size = path.stat().st_size
            if size > MAX_FILE_BYTES:
                raise ScenarioError(f"cannot read scenario file {text_arg!r}: {format_bytes(size)}, more than the "
                                    f"limit {format_bytes(MAX_FILE_BYTES)} for a scenario file (docs/scenario.md, "
                                    "\"Limits\")")
            text = path.read_bytes().decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"cannot read scenario file {text_arg!r}: not UTF-8 text "
                                f"(byte {exc.start}: {exc.reason})") from None
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario file {text_arg!r}: {exc.strerror or exc}") from None
        return text, text_arg
    if path.exists():
        raise ScenarioError(f"cannot read scenario file {text_arg!r}: not a regular file")
    names = builtin_names()
    if not is_path_obj and text_arg in names:
        return builtin_text(text_arg), f"builtin:{text_arg}"
    if is_path_obj or _looks_like_path(text_arg):
        raise ScenarioError(f"cannot read scenario file {text_arg!r}: no such file "
                            f"(built-in scenarios: {', '.join(names)})")
    import difflib

    close = difflib.get_close_matches(text_arg, names, n=1)
    raise ScenarioError(f"unknown scenario {text_arg!r}: no such file and no such built-in "
                        + (f"(did you mean {close[0]!r}?) " if close else "") + f"(available: {', '.join(names)})")


def builtin_summaries() -> list[tuple[str, str]]:
    """(name, first line of its description) of every built-in, marking the default."""
    out = []
    for name in builtin_names():
        try:
            data = tomllib.loads(builtin_text(name))
            first = str(data.get("description", "")).strip().splitlines()
            text = first[0] if first else ""
        except tomllib.TOMLDecodeError as exc:  # a broken built-in is a bug; say so instead of crashing
            text = f"(unreadable: {exc})"
        out.append((name, text + (" [default]" if name == DEFAULT_BUILTIN else "")))
    return out
