"""Dotted-path overrides of scenario data (the CLI's --duration/--step/--seed, sweeps).

``scenario_with(s, {"decision.gamma": 0.01, "sensors[0].field_of_regard.range_km": 2e4})``
replaces values in the scenario's data and validates the result again, so an override
that breaks a rule (a step longer than the duration, say) is reported like a bad file.
Setting one member of a group of alternatives (duration_s / duration_sidereal_days;
nu_deg / M_deg / longitude_deg; longitude_deg / site; n_rings / ring_edges_km; matrix / beta_diag + nu)
drops the other members given in the same table; two members in one call are refused.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from ssa.scenario._problems import ScenarioError, format_path
from ssa.scenario.limits import MAX_NESTING, too_deep

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_INDEX = re.compile(r"\[(\d+)\]")

#: setting a key drops the other keys of its group from the same table
_ALTERNATIVES = [
    ("duration_s", "duration_sidereal_days"),
    ("nu_deg", "M_deg", "longitude_deg"),
    ("longitude_deg", "site"),
    ("n_rings", "ring_edges_km"),
    ("matrix", "beta_diag"),
    ("matrix", "nu"),
]


def parse_path(path: str) -> list[str | int]:
    """'sensors[0].field_of_regard.range_km' -> ['sensors', 0, 'field_of_regard', 'range_km']."""
    out: list[str | int] = []
    if not isinstance(path, str) or not path:
        raise ScenarioError(f"override path {path!r}: expected a dotted path such as 'decision.gamma'")
    for seg in path.split("."):
        m = _SEGMENT.fullmatch(seg)
        if m is None:
            if re.search(r"\[\s*-\s*\d+\s*\]", seg):
                raise ScenarioError(f"override path {path!r}: {seg!r}: an index counts from 0 (no negative "
                                    "indices); expected e.g. 'sensors[0]'")
            raise ScenarioError(f"override path {path!r}: cannot read {seg!r}; expected a dotted path such as "
                                "'decision.gamma' or 'sensors[0].field_of_regard.range_km'")
        out.append(m.group(1))
        out.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return out


def _plain(value: Any) -> Any:
    """numpy scalars/arrays -> Python values (the schema is strict about types)."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _check_index(node: Any, index: int, where: str, path: str) -> None:
    """ScenarioError unless ``node`` (at ``where`` in override ``path``) is a list holding ``index``."""
    if not isinstance(node, list):
        raise ScenarioError(f"override path {path!r}: {where!r} is not an array")
    if index >= len(node):
        raise ScenarioError(f"override path {path!r}: index {index} out of range (the array has "
                            f"{len(node)} item(s))")


def _set(data: dict, parts: list[str | int], value: Any, path: str) -> None:
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        here = format_path(tuple(parts[: depth + 1]))
        if isinstance(part, int):
            _check_index(node, part, here, path)
            nxt = node[part]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(f"override path {path!r}: {here!r} is not a table")
            nxt = node.get(part)
            if nxt is None:  # an optional table not given (e.g. communication): start it empty
                nxt = [] if isinstance(parts[depth + 1], int) else {}
                node[part] = nxt
        node = nxt
    last = parts[-1]
    parent = format_path(tuple(parts[:-1]))
    if isinstance(last, int):
        _check_index(node, last, parent, path)
        node[last] = value
        return
    if not isinstance(node, dict):
        raise ScenarioError(f"override path {path!r}: {parent!r} is not a table")
    for group in _ALTERNATIVES:
        if last in group:
            for other in group:
                if other != last:
                    node.pop(other, None)
    if last == "ring_edges_km":
        node.pop("r_min_km", None)
        node.pop("r_max_km", None)
    node[last] = value


def _refuse_alternatives(paths: list[str]) -> None:
    """ScenarioError if two of ``paths`` set alternatives of one table (e.g. duration_s and
    duration_sidereal_days): setting one drops the other, so one of them would be lost."""
    seen: dict[tuple, str] = {}
    for path in paths:
        parts = parse_path(path)
        if not parts or isinstance(parts[-1], int):
            continue
        for group in _ALTERNATIVES + [("ring_edges_km", "r_min_km"), ("ring_edges_km", "r_max_km")]:
            if parts[-1] in group:
                key = (tuple(parts[:-1]), group)
                if key in seen and parse_path(seen[key])[-1] != parts[-1]:
                    raise ScenarioError(f"override paths {seen[key]!r} and {path!r}: alternatives (setting one "
                                        "drops the other); give one of them")
                seen.setdefault(key, path)


def apply_overrides(data: dict, overrides: Mapping[str, Any]) -> dict:
    """Set each dotted path of ``overrides`` in ``data`` (a scenario's dumped dict), in place.

    Returns the values as applied (numpy values made plain). A path that does not fit
    the data raises ``ScenarioError`` naming it; validation is the caller's
    (:func:`ssa.scenario.scenario_with`).
    """
    _refuse_alternatives(list(overrides))
    applied = {}
    for path, value in overrides.items():
        if isinstance(value, (dict, list, tuple)) and too_deep(value, MAX_NESTING - len(parse_path(path))) is not None:
            raise ScenarioError(f"override path {path!r}: the value nests arrays or tables more than {MAX_NESTING} "
                                "deep (a scenario needs at most 5)")
        value = _plain(value)
        _set(data, parse_path(path), value, path)
        applied[path] = value
    return applied
