"""A self-contained HTML report of one recording: summary, tables and every figure.

``write_report(rec, out_dir)`` writes ``out_dir/index.html``: one file, no external
assets (figures are embedded as base64 PNG ``data:`` URIs, styles inline), so it can be
mailed or attached to an issue as is. Sections (each an ``<section id=...>``):
``summary`` (scenario, seed, status, steps), ``sensors`` and ``objects`` (tables),
``architecture`` (step 0), ``metrics`` (J, c_obs), ``errors`` (per sensor and summed),
``cells`` (P and H of each object's initial cell, seed Figures 5.12-5.15) and ``maps``
(each sensor's uncertainty map at the last step); a recording with the tracking topics
also gets ``tracking`` (:data:`TRACKING_SECTION`: looks, tracks and custody lines, and the
custody, looks, track-error and NEES figures; docs/tracking.md).
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
import shutil
from pathlib import Path

import numpy as np

from ssa.viz import plots
from ssa.viz.palette import STATUS_COLOURS

__all__ = ["write_report", "render_html", "SECTIONS", "TRACKING_SECTION", "figure_png"]

#: section ids, in order
SECTIONS = ("summary", "sensors", "objects", "architecture", "metrics", "errors", "cells", "maps")
#: the section after them in a report of a recording with tracking topics
TRACKING_SECTION = "tracking"

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left}
th{background:#f2f2f2}td.n{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.9em;color:#555}
pre{background:#f7f7f7;padding:.8em;overflow-x:auto;font-size:.85em}nav a{margin-right:.8em}
""" + "".join(f".status-{status}{{color:{colour};font-weight:bold}}" for status, colour in STATUS_COLOURS.items()) + "\n"


def figure_png(fig, dpi: int = 90) -> bytes:
    """The PNG bytes of a matplotlib figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _img(fig, alt: str, caption: str, dpi: int) -> str:
    data = base64.b64encode(figure_png(fig, dpi)).decode("ascii")
    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


class _Cell(str):
    """A table cell with a CSS class (its text is still escaped)."""

    css: str = ""

    @classmethod
    def of(cls, text, css: str) -> "_Cell":
        c = cls(text)
        c.css = css
        return c


def _table(header: list[str], rows: list[list], numeric: set[int] = frozenset()) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = []
    for r in rows:
        cells = []
        for i, v in enumerate(r):
            css = " ".join(c for c in ("n" if i in numeric else "", getattr(v, "css", "")) if c)
            cells.append(f'<td class="{css}">{html.escape(str(v))}</td>' if css else f"<td>{html.escape(str(v))}</td>")
        body.append(f"<tr>{''.join(cells)}</tr>")
    return f"<table><thead><tr>{th}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _hours(t) -> str:
    if t is None or (isinstance(t, float) and not math.isfinite(t)):
        return "never"
    t = float(t)
    d, rem = divmod(t, 86400.0)
    h, rem = divmod(rem, 3600.0)
    m = rem / 60.0
    return (f"{int(d)} d " if d else "") + f"{int(h)} h {m:.0f} min"


def _label(k: int, n_states: int) -> str:
    names = plots.state_names(n_states)
    return names[k] if 0 <= k < len(names) else str(k)


def _summary(rec) -> str:
    md = rec.metadata if isinstance(rec.metadata, dict) else {}
    status = str(rec.status)
    T = int(rec.n_steps)
    t_end = float(rec.t_s[-1]) if T else 0.0
    rows = [
        ["scenario", md.get("scenario_name", "?")],
        ["seed", md.get("seed", "?")],
        ["status", _Cell.of(status + (" (file truncated)" if getattr(rec, "truncated", False) else ""),
                            f"status-{status}")],
        ["steps recorded", f"{T}" + (f" of {rec.n_steps_planned} planned" if getattr(rec, "n_steps_planned", T) != T
                                     else "")],
        ["time step", f"{float(rec.step_s):g} s"],
        ["simulated time", f"{t_end / 3600.0:.2f} h ({_hours(t_end)})"],
        ["cells x states", f"{rec.n_cells} x {rec.n_states}"],
        ["sensors / objects", f"{len(rec.sensor_ids)} / {len(rec.object_ids)}"],
        ["ssa-sim version", md.get("version", "?")],
        ["command line", md.get("command_line", "?")],
    ]
    out = _table(["run", ""], rows)
    text = getattr(rec, "scenario_text", "") or md.get("scenario", "")
    if text:
        out += f"<details><summary>scenario TOML</summary><pre>{html.escape(text)}</pre></details>"
    return out


def _sensor_table(rec, m) -> str:
    cols = [int(s) for s in m.sensor_ids]
    rows = []
    for s in rec.sensors:
        i = cols.index(int(s.id))
        if rec.n_steps:
            last = [np.asarray(m.arrays[k])[-1, i] for k in ("n_obs_total", "n_decided", "missed", "false",
                                                             "misclassified")]
            values = [f"{np.asarray(m.arrays['J'])[-1, i]:.4f}", *(int(v) for v in last)]
        else:  # no complete step: nothing to show at the last step
            values = ["-"] * 6
        rows.append([f"V{s.id}", s.name, s.kind, f"{s.max_range_km:,.0f}", f"{math.degrees(s.max_half_angle_rad):.1f}",
                     f"{s.comm_range_km:,.0f}", s.policy, *values])
    return _table(["sensor", "name", "kind", "range [km]", "half angle [deg]", "comm range [km]", "policy",
                   "J (last step)", "observations", "decided cells", "missed", "false", "misclassified"],
                  rows, numeric=set(range(3, 13)) - {6})


def _outcomes(rec) -> dict[int, object]:
    out = rec.object_outcomes()  # from /ssa/summary, or recomputed from the steps of a truncated file
    if isinstance(out, dict):
        return {int(k): v for k, v in out.items()}
    return {int(o.id): o for o in out}


def _object_table(rec, cells0) -> str:
    outc = _outcomes(rec)
    rows = []
    for k, o in enumerate(rec.objects):
        oc = outc.get(int(o.id))
        fv = getattr(oc, "first_view_s", None) if oc is not None else None
        fc = getattr(oc, "first_correct_s", None) if oc is not None else None
        by = getattr(oc, "first_correct_sensor", None) if oc is not None else None
        rows.append([f"O{o.id}", _label(int(o.label), 3), f"{o.a_km:,.1f}", f"{o.e:.4f}",
                     f"{math.degrees(o.omega_rad):.1f}", int(cells0[k]) if k < len(cells0) else "?",
                     "unknown" if oc is None else _hours(fv), "unknown" if oc is None else _hours(fc),
                     "-" if by is None else f"V{by}"])
    return _table(["object", "class", "a [km]", "e", "omega [deg]", "initial cell", "first seen",
                   "first decided correctly", "by"], rows, numeric={2, 3, 4, 5})


#: cell figures in a report at most (one per distinct start cell of the objects, in object order):
#: each takes about a second to draw, and a page of 50 is not read
MAX_CELL_FIGURES = 12


def render_html(rec, *, title: str | None = None, dpi: int = 90) -> str:
    """The report of Recording ``rec`` as one HTML string (figures embedded)."""
    import matplotlib

    md = rec.metadata if isinstance(rec.metadata, dict) else {}
    name = md.get("scenario_name", "recording")
    title = title or f"ssa-sim report: {name}"
    with matplotlib.rc_context({"figure.max_open_warning": 0}):
        m = rec.metrics()
        truth = rec.truth_tracks()
        cells0 = np.asarray(truth.cells)[:, 0] if len(truth.ids) and rec.n_steps else np.zeros(0, int)
        last = rec.n_steps - 1
        parts = {"summary": _summary(rec), "sensors": _sensor_table(rec, m), "objects": _object_table(rec, cells0)}
        if not rec.n_steps:  # a file cut before its first complete step: the tables, no figures
            parts.update(dict.fromkeys(SECTIONS[3:], "<p>No complete step is recorded: no figure.</p>"))
            return _page(title, md, parts)
        parts["architecture"] = _img(plots.architecture_figure(rec, 0), "architecture at step 0",
                                     "The grid, sensors (triangles: ground, stars: space), their fields of regard, "
                                     "objects (diamonds: F black, G vermillion) and tracks over the run, "
                                     "Earth-fixed frame, at step 0 (seed Figure 5.11).", dpi)
        if not len(rec.sensor_ids):  # nothing per sensor to draw
            parts.update(dict.fromkeys(SECTIONS[4:], "<p>The recording has no sensors: no figure.</p>"))
            return _page(title, md, parts)
        parts["metrics"] = _img(plots.metrics_figure(rec), "J and c_obs over time",
                                "Uncertainty cost J (5.17) and observation cost c_obs = gamma J per sensor.", dpi)
        parts["errors"] = (
            _img(plots.errors_figure(rec, combine=True), "wrong decisions, summed",
                 "Cells decided wrongly, summed over the sensors' maps (seed Figure 5.4).", dpi)
            + _img(plots.errors_figure(rec), "wrong decisions per sensor", "The same, per sensor.", dpi))
        cell_parts = []
        seen = set()
        left = []  # objects past MAX_CELL_FIGURES whose start cell is drawn nowhere
        for k, o in enumerate(rec.objects):
            c = int(cells0[k]) if k < len(cells0) else -1
            if c < 0:
                cell_parts.append(f"<p>O{o.id} starts outside the domain: no cell plot.</p>")
                continue
            if c in seen:
                continue
            if len(seen) == MAX_CELL_FIGURES:
                left.append(o.id)
                continue
            seen.add(c)
            states = plots.default_cell_states(rec, c)
            cell_parts.append(_img(
                plots.cell_figure(rec, c), f"cell {c}",
                f"Cell {c}, where O{o.id} (class {_label(int(o.label), 3)}) starts: P(X = {states[0]}) and the "
                f"entropy H for the sensors whose belief in the cell moved (seed Figures 5.12-5.15).", dpi))
        if left:
            shown = ", ".join(f"O{i}" for i in left[:20]) + (f" and {len(left) - 20} more" if len(left) > 20 else "")
            cell_parts.append(f"<p>The start cells of the first {MAX_CELL_FIGURES} objects are drawn; not "
                              f"drawn: {shown} (<code>ssa-sim plot REC --figure cell --cell C</code> draws any "
                              "cell).</p>")
        parts["cells"] = "".join(cell_parts) or "<p>No objects.</p>"
        parts["maps"] = "".join(
            _img(plots.map_figure(rec, int(s), last), f"uncertainty map of V{s}",
                 f"V{s}'s entropy per cell after the last step ({last}), with its decisions and the true objects.", dpi)
            for s in rec.sensor_ids)
        from ssa.replay.tracking import has_tracking

        if has_tracking(rec):
            parts[TRACKING_SECTION] = _tracking_section(rec, dpi)
    return _page(title, md, parts)


def _tracking_section(rec, dpi: int) -> str:
    """Search and track: the summary lines and the four tracking figures (docs/figures.md)."""
    from ssa.replay.tracking import CONFIRMED, summary_lines, track_errors
    from ssa.viz import tracking_figures as tf

    lines = "".join(f"<p>{html.escape(line)}</p>" for line in summary_lines(rec))
    err = track_errors(rec)
    if not np.any((err.rows.status == CONFIRMED) & err.has_object):
        confirmed = "<p>No confirmed track with an object yet: no track errors or NEES to draw.</p>"
    else:
        confirmed = (_img(tf.tracks_figure(rec), "track errors",
                          "Position error of a few tracks against their objects' true positions, with 3-sigma "
                          "bounds.", dpi)
                     + _img(tf.nees_figure(rec), "NEES",
                            "Mean NEES of the confirmed tracks per step against the chi-square 95 % band of such a "
                            "mean (4 degrees of freedom); docs/tracking.md, Limits.", dpi))
    return (lines
            + _img(tf.custody_figure(rec), "custody per object",
                   "Custody per object: blue while some track holds it inside its 3-sigma position ellipse, orange "
                   "tracked but outside, vermillion no track any more, white before its first track.", dpi)
            + _img(tf.looks_figure(rec), "search and track looks",
                   "Looks per step and sensor: search looks (cells) and track looks (measurements of its tracks).",
                   dpi)
            + confirmed)


def _page(title: str, md: dict, parts: dict[str, str]) -> str:
    """The HTML page of the report's sections ``parts`` (section name -> HTML)."""
    heads = {"summary": "Summary", "sensors": "Sensors", "objects": "Objects", "architecture": "Architecture",
             "metrics": "Search and observation cost", "errors": "Wrong decisions", "cells": "Cells of the objects",
             "maps": "Uncertainty maps (last step)", TRACKING_SECTION: "Search and track"}
    shown = SECTIONS + ((TRACKING_SECTION,) if TRACKING_SECTION in parts else ())
    nav = "".join(f'<a href="#{s}">{heads[s]}</a>' for s in shown)
    body = "".join(f'<section id="{s}"><h2>{heads[s]}</h2>{parts[s]}</section>' for s in shown)
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1><nav>{nav}</nav>{body}"
            f"<footer><p>Written by ssa-sim {html.escape(md.get('version', ''))}; figures in the Okabe-Ito "
            f"palette; distances in km, times from the epoch.</p></footer></body></html>\n")


def write_report(rec, out_dir, *, title: str | None = None, dpi: int = 90) -> Path:
    """Write ``out_dir/index.html`` for Recording ``rec``; returns its path.

    ``out_dir`` is created if missing (its parent must exist); an existing
    ``index.html`` there is replaced. On error nothing new is left behind.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output: {str(out)!r} exists and is not a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"output: {str(out)!r}: directory {str(parent)!r} does not exist")
    created = not out.exists()
    target = out / "index.html"
    tmp = out / f".index.html.{os.getpid()}.partial"
    try:
        text = render_html(rec, title=title, dpi=dpi)
        out.mkdir(exist_ok=True)
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        if created and out.is_dir():
            shutil.rmtree(out, ignore_errors=True)
        raise
    return target
