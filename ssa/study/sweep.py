"""Parameter sweeps: ``PATH=V1,V2,...`` over any scenario field, and their cartesian product.

A sweep names a scenario field by the dotted path of :func:`ssa.scenario.scenario_with`
(``decision.gamma``, ``sensors[0].field_of_regard.range_km``, ``populations[0].count``)
and gives its values as text. One special form: ``<array>.count`` on a top-level array
of tables (``sensors``, ``objects``, ``populations``) keeps the first n items, so
``sensors.count=2,3,5`` runs with the first 2, 3 and 5 sensors of the file.

Values are read with the type of the field's current value (int, float, bool, string,
array; an integral float such as ``1e4`` is accepted for an int field); a field the
scenario leaves unset is read as a TOML value (``2e4``, ``true``, ``[0.8, 0.1, 0.1]``)
or else as a bare string. Commas inside brackets do not split values, so
``prior.probabilities=[0.8,0.1,0.1],[0.6,0.2,0.2]`` gives two values. Every value is
applied to the scenario and re-validated when the sweep is parsed, so a bad path or
value is an :class:`~ssa.errors.InputError` naming the path before any run starts.
"""

from __future__ import annotations

import itertools
import math
import tomllib
import warnings
from dataclasses import dataclass
from typing import Any

from ssa.errors import InputError
from ssa.scenario import ScenarioWarning, scenario_with
from ssa.scenario.overrides import parse_path
from ssa.scenario.toml_read import read_toml_value, toml_float

#: top-level arrays of tables that ``<array>.count`` can truncate
COUNTABLE = ("sensors", "objects", "populations")

_MISSING = object()


@dataclass(frozen=True)
class Sweep:
    """One swept field: ``path`` (as given, the column name in result tables) and its values."""

    path: str
    values: tuple

    def __post_init__(self):
        if not self.values:
            raise InputError(f"sweep {self.path}: expected at least one value")

    @property
    def is_count(self) -> bool:
        """True for the special ``<array>.count`` (keep the first n items)."""
        return _count_target(self.path) is not None


def _count_target(path: str) -> str | None:
    parts = path.split(".")
    if len(parts) == 2 and parts[0] in COUNTABLE and parts[1] == "count":
        return parts[0]
    return None


def split_values(text: str) -> list[str]:
    """Split ``"a,[1,2],b"`` on the commas outside brackets and quotes -> ``["a", "[1,2]", "b"]``."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return out


def _current_value(data: Any, parts: list) -> Any:
    node = data
    for part in parts:
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return _MISSING
            node = node[part]
        else:
            if not isinstance(node, dict) or node.get(part) is None:
                return _MISSING
            node = node[part]
    return node


def _toml_value(text: str) -> Any:
    try:
        return read_toml_value(text)
    except tomllib.TOMLDecodeError:
        return _MISSING
    except ValueError as exc:  # a number out of float64's range
        raise InputError(f"sweep value {text!r}: {exc}") from None


def _parse_int(text: str) -> int | None:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        x = float(text)
    except ValueError:
        return None
    return int(x) if math.isfinite(x) and x == int(x) else None


def parse_value(text: str, current: Any, path: str) -> Any:
    """``text`` read with the type of ``current`` (the field's present value, or _MISSING)."""
    t = text.strip()
    if not t:
        raise InputError(f"sweep {path}: empty value; expected {path}=V1,V2,...")
    if current is _MISSING or current is None:
        v = _toml_value(t)
        return t if v is _MISSING else v
    if isinstance(current, bool):
        low = t.lower()
        if low in ("true", "1", "yes"):
            return True
        if low in ("false", "0", "no"):
            return False
        raise InputError(f"sweep {path}: {t!r}: expected true or false (the type of {path})")
    if isinstance(current, int):
        v = _parse_int(t)
        if v is None:
            raise InputError(f"sweep {path}: {t!r}: expected an integer (the type of {path}, now {current!r})")
        return v
    if isinstance(current, float):
        try:
            x = float(t)
        except ValueError:
            raise InputError(f"sweep {path}: {t!r}: expected a number (the type of {path}, now {current!r})") from None
        try:
            return toml_float(t) if math.isinf(x) or x == 0.0 else x
        except ValueError as exc:  # out of float64's range
            raise InputError(f"sweep {path}: {exc}") from None
    if isinstance(current, str):
        if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":
            return t[1:-1]
        return t
    if isinstance(current, (list, dict)):
        v = _toml_value(t)
        if v is _MISSING or not isinstance(v, type(current)):
            kind = "an array such as [0.8, 0.1, 0.1]" if isinstance(current, list) else "an inline table"
            raise InputError(f"sweep {path}: {t!r}: expected {kind} (the type of {path})")
        return v
    v = _toml_value(t)
    return t if v is _MISSING else v


def parse_sweep(text: str, scenario) -> Sweep:
    """``"PATH=V1,V2,..."`` -> :class:`Sweep`, every value checked against ``scenario``."""
    if "=" not in text:
        raise InputError(f"sweep {text!r}: expected PATH=V1,V2,... (e.g. decision.gamma=0.01,0.05)")
    path, _, rest = text.partition("=")
    path = path.strip()
    if not path:
        raise InputError(f"sweep {text!r}: missing the field path before '='")
    return make_sweep(path, split_values(rest), scenario)


def make_sweep(path: str, values, scenario) -> Sweep:
    """A :class:`Sweep` of ``path`` over ``values`` (text is parsed with the field's type;
    other values are used as given), each value validated on ``scenario``."""
    data = scenario.model_dump()
    target = _count_target(path)
    if target is not None:
        n_max = len(data[target])
        n_min = 1 if target == "sensors" else 0
        parsed = []
        for v in values:
            n = _parse_int(str(v)) if isinstance(v, str) else v
            if isinstance(n, bool) or not isinstance(n, int) or not n_min <= n <= n_max:
                raise InputError(f"sweep {path}: {v!r}: expected an integer {n_min}..{n_max} (keep the first n "
                                 f"of the scenario's {n_max} {target})")
            parsed.append(n)
    else:
        try:
            parts = parse_path(path)
        except InputError as exc:
            raise InputError(f"sweep {path}: {exc}") from None
        current = _current_value(data, parts)
        parsed = [parse_value(v, current, path) if isinstance(v, str) else v for v in values]
    seen = set()
    for v in parsed:
        key = repr(v)
        if key in seen:
            raise InputError(f"sweep {path}: value {v!r} given twice")
        seen.add(key)
    sweep = Sweep(path, tuple(parsed))
    with warnings.catch_warnings():  # each value alone, to name a bad one; its warnings belong to the whole points
        warnings.simplefilter("ignore", ScenarioWarning)
        for v in sweep.values:
            apply_point(scenario, {path: v})  # raises InputError naming the path
    return sweep


def sweep_points(sweeps) -> list[dict]:
    """Cartesian product of the sweeps, first sweep varying slowest: a list of {path: value}.

    No sweeps -> one empty point (the scenario as is).
    """
    sweeps = list(sweeps)
    paths = [s.path for s in sweeps]
    if len(set(paths)) != len(paths):
        dup = next(p for p in paths if paths.count(p) > 1)
        raise InputError(f"sweep {dup}: swept twice; give all its values in one sweep")
    return [dict(zip(paths, combo)) for combo in itertools.product(*(s.values for s in sweeps))]


def apply_point(scenario, point: dict):
    """The scenario with one sweep point applied (``<array>.count`` first, then paths in order),
    re-validated; an :class:`InputError` names the point on failure."""
    if not point:
        return scenario
    overrides: dict[str, Any] = {}
    dumped = None
    for path, value in point.items():
        target = _count_target(path)
        if target is not None:
            if dumped is None:
                dumped = scenario.model_dump(exclude_none=True)
            overrides[target] = dumped.get(target, [])[: int(value)]
    for path, value in point.items():
        if _count_target(path) is None:
            overrides[path] = value
    try:
        return scenario_with(scenario, overrides)
    except InputError as exc:
        shown = ", ".join(f"{k}={v!r}" for k, v in point.items())
        raise InputError(f"sweep {shown}: {exc}") from None
