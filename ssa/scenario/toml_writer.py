"""A small TOML writer for scenario data (tables, arrays of tables, scalars, arrays).

``tomllib`` only reads; the scenario's effective configuration is written back with
this. Top-level tables become ``[table]`` sections, top-level lists of tables
``[[table]]`` sections, and tables nested inside those inline tables. Floats are
written with ``repr`` so they read back bit for bit.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write a non-finite float {v!r} to a scenario")
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }" if v else "{}"
    raise TypeError(f"cannot write {type(v).__name__} value {v!r} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _emit(d: dict, prefix: str, lines: list[str]) -> None:
    for k, v in d.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in d.items():
        name = prefix + _key(k)
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{name}]")
            _emit(v, name + ".", lines)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                # inside an array of tables, keep sub-tables inline (one entry reads as one block)
                for kk, vv in item.items():
                    if _is_table_array(vv):
                        continue
                    lines.append(f"{_key(kk)} = {_value(vv)}")
                for kk, vv in item.items():
                    if _is_table_array(vv):
                        for sub in vv:
                            lines.append(f"[[{name}.{_key(kk)}]]")
                            lines.extend(f"{_key(a)} = {_value(b)}" for a, b in sub.items())


def dumps(data: dict, header: str | None = None) -> str:
    """TOML text of a nested dict of str/int/float/bool/list/dict values."""
    lines: list[str] = [header] if header else []
    _emit(data, "", lines)
    return "\n".join(lines).lstrip("\n") + "\n"
