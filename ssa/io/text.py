"""Text tables and numbers as the command line prints them: one formatter for every table.

:func:`format_table` aligns columns (numbers to the right, words to the left) in two
styles: ``"plain"`` (two spaces between columns, a dashed rule under the header) and
``"markdown"`` (a pipe table whose cells are padded so that it also reads aligned in a
terminal). :func:`format_number` writes a number the one way tables do. Strings only: no
numpy, nothing below this module but the standard library.
"""

from __future__ import annotations

import math
import re
from typing import Sequence

__all__ = ["SENSOR_COLUMNS", "SENSOR_LEGEND", "format_number", "format_table", "looks_numeric", "tracking_lines"]

#: the per-sensor table of ``ssa-sim run`` and ``ssa-sim replay``, and the line that explains it
SENSOR_COLUMNS = ("id", "name", "kind", "observations", "J", "decided", "missed", "false", "misclassified")
SENSOR_LEGEND = ("observations: looks taken; J: mean cell entropy / ln 3 (1 unknown, 0 certain); decided: cells "
                 "declared; missed / false / misclassified: wrong declarations (object called empty / empty called "
                 "object / wrong class)")

#: a cell that reads as a number, possibly with an interval or a note after it: "1.5", "-2e-3 [0, 4]", "12 (n=3)"
_NUMERIC = re.compile(r"^[-+]?(\d|\.\d|inf|nan)", re.IGNORECASE)


def looks_numeric(cell: str) -> bool:
    """True if a table cell starts with a number (so it is aligned to the right); "-" (missing) too."""
    return cell == "-" or bool(_NUMERIC.match(cell))


def format_number(x, digits: int = 4) -> str:
    """``x`` for a table: "-" if missing (None or NaN), an integer exactly, 0 as "0", else
    ``digits`` significant digits (trailing zeros kept, so a column reads evenly), in
    scientific notation below 1e-3 or from 1e5 on in magnitude."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int) or (hasattr(x, "dtype") and getattr(x.dtype, "kind", "") in "iu"):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    if abs(x) < 1e-3 or abs(x) >= 1e5:
        return f"{x:.{max(digits - 1, 0)}e}"
    text = f"{x:#.{digits}g}"
    return text[:-1] if text.endswith(".") else text


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]], *, style: str = "plain",
                 right: Sequence[int] | None = None) -> str:
    """Rows of string cells under ``header`` as an aligned table (no trailing newline).

    ``right``: the column indices to align right; default every column whose cells all
    look numeric (:func:`looks_numeric`; the header does not count). ``style``: "plain" or
    "markdown" (right-aligned columns get a ``---:`` rule).
    """
    if style not in ("plain", "markdown"):
        raise ValueError(f"style must be 'plain' or 'markdown'; got {style!r}")
    header = [str(h) for h in header]
    rows = [[str(c) for c in r] for r in rows]
    for r in rows:
        if len(r) != len(header):
            raise ValueError(f"a row has {len(r)} cells for {len(header)} columns: {r!r}")
    if right is None:
        right = [j for j in range(len(header)) if rows and all(looks_numeric(r[j]) for r in rows)]
    right = set(right)
    widths = [max([len(h)] + [len(r[j]) for r in rows]) for j, h in enumerate(header)]
    if style == "markdown":
        widths = [max(w, 3) for w in widths]

    def cells(values):
        return [v.rjust(w) if j in right else v.ljust(w) for j, (v, w) in enumerate(zip(values, widths))]

    if style == "plain":
        lines = ["  ".join(cells(header)), "  ".join("-" * w for w in widths), *("  ".join(cells(r)) for r in rows)]
        return "\n".join(line.rstrip() for line in lines)
    rule = ["-" * (w - 1) + ":" if j in right else "-" * w for j, w in enumerate(widths)]
    return "\n".join("| " + " | ".join(c) + " |" for c in [cells(header), rule, *(cells(r) for r in rows)])


def budget_text(looks_per_step: int | None, allocation: str) -> str:
    """The looks budget as the summaries say it: "unlimited" or "4 per sensor per step (risk)"."""
    return "unlimited" if looks_per_step is None else f"{int(looks_per_step)} per sensor per step ({allocation})"


def tracking_lines(search_looks: int, track_looks: int, *, budget: str | None = None, tracks: dict | None = None
                   ) -> list[str]:
    """The search-and-track lines of ``ssa-sim run`` and ``ssa-sim replay``: the looks (and
    the budget, when known), then, given ``tracks``, one line from its keys ``live`` (tracks
    at the end), ``sensors``, ``tracked`` (objects ever tracked), ``objects``,
    ``in_custody`` (at the end), ``custody`` (mean fraction after the first track, or None),
    ``custody_off_geo`` (the same over the tracked objects off GEO, or None) and ``error_km`` (median position error over the confirmed track-steps [km], or None)."""
    out = [f"looks: {search_looks} search, {track_looks} track" + (f"; budget {budget}" if budget else "")]
    if tracks is not None:
        t = tracks
        out.append(f"tracks at the end: {t['live']} over {t['sensors']} sensors; objects ever tracked: "
                   f"{t['tracked']}/{t['objects']}; in custody (within 3 sigma of a track) at the end: "
                   f"{t['in_custody']}; mean custody after the first track: "
                   + (f"{100 * t['custody']:.0f}%" if t["custody"] is not None else "-")
                   + (f" (off GEO: {100 * t['custody_off_geo']:.0f}%)" if t.get("custody_off_geo") is not None else "")
                   + (f"; confirmed-track position error, median over track-steps: {t['error_km']:.2f} km"
                      if t["error_km"] is not None else ""))
    return out
