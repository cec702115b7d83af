"""Metric against a swept parameter, with interval error bars (a matplotlib Figure, no pyplot).

Readable by design: points with error bars, joined by a faint line only along a numeric
axis of three or more points (two points or categories are not a curve); every series
has a legend entry; a metric that is never negative (counts, costs, times) gets an axis
from 0, its bars clipped at 0, and at least 0..1 when it is zero throughout. Colours
and markers come from ``ssa.viz.palette``.
"""

from __future__ import annotations

import io
import os
from typing import Sequence

import numpy as np

from ssa.errors import InputError
from ssa.io.files import check_data_output, write_atomic
from ssa.study.table import Table
from ssa.viz.palette import LINE_STYLES, MARKERS, sensor_colour


def _numeric(values: np.ndarray) -> bool:
    return values.dtype.kind in "if"


def plot_metric(agg: Table, metrics: str | Sequence[str], x: str | None, path: str | os.PathLike, *,
                title: str = "", level_label: str = "95 % interval", overwrite: bool = False) -> None:
    """Write ``metric_figure(agg, metrics, x, ...)`` to ``path`` (.png, .svg or .pdf), through a
    temporary file so a failure leaves no half file and any earlier file untouched. An existing
    file is replaced only with ``overwrite``, and an MCAP recording never (InputError)."""
    from ssa.viz.plots import figure_format

    check_data_output(path, "path", overwrite=overwrite)
    try:
        fmt = figure_format(path)
    except ValueError as exc:
        raise InputError(str(exc).replace("output:", "path:", 1)) from None
    fig = metric_figure(agg, metrics, x, title=title, level_label=level_label)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format=fmt)
    write_atomic(path, buf.getvalue())


def metric_figure(agg: Table, metrics: str | Sequence[str], x: str | None, *, title: str = "",
                  level_label: str = "95 % interval"):
    """Each metric's ``<m>_mean`` against column ``x`` of an aggregate table, with error
    bars from ``<m>_lo`` to ``<m>_hi``; one panel per metric, one series per value of the
    other sweep columns. ``x`` None (no sweep): the points are placed at 0..P-1. A
    numeric positive ``x`` spanning a factor >= 20 gets a log axis. Returns the Figure.
    """
    from matplotlib.figure import Figure

    metrics = [metrics] if isinstance(metrics, str) else list(metrics)
    for m in metrics:
        agg[f"{m}_mean"]  # KeyError naming the column
    others = [c for c in agg.columns if c not in ("point", "runs", "failed") and c != x
              and not any(c.startswith(f"{m}_") for m in _all_metrics(agg))]
    xs = agg[x] if x is not None else np.arange(len(agg), dtype=float)
    categorical = not _numeric(xs)
    if categorical:
        labels = list(dict.fromkeys(str(v) for v in xs))
        xpos = np.array([labels.index(str(v)) for v in xs], dtype=float)
    else:
        xpos = xs.astype(float)
    n = len(metrics)
    ncols = 1 if n == 1 else 2
    nrows = (n + ncols - 1) // ncols
    fig = Figure(figsize=(5.2 * ncols, 3.6 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    groups: dict[tuple, list[int]] = {}
    for i in range(len(agg)):
        groups.setdefault(tuple(agg[c][i] for c in others), []).append(i)
    log_x = not categorical and bool(np.all(xpos > 0)) and xpos.max() / xpos.min() >= 20
    dodge = _dodge(xpos, len(groups), log_x)
    for k, m in enumerate(metrics):
        ax = axes[k // ncols][k % ncols]
        mean, lo, hi = agg[f"{m}_mean"], agg[f"{m}_lo"], agg[f"{m}_hi"]
        finite = mean[np.isfinite(mean)]
        nonneg = bool(finite.size) and bool(np.all(finite >= 0))
        for g, (key, idx) in enumerate(groups.items()):
            idx = np.array(idx)
            order = idx[np.argsort(xpos[idx], kind="stable")]
            low = np.maximum(lo[order], 0.0) if nonneg else lo[order]
            err = np.vstack([mean[order] - low, hi[order] - mean[order]])
            err = np.where(np.isfinite(err), np.maximum(err, 0.0), 0.0)
            label = ", ".join(f"{c}={v}" for c, v in zip(others, key)) or f"mean, bars: {level_label}"
            joined = not categorical and order.size >= 3
            ax.errorbar(dodge(xpos[order], g), mean[order], yerr=err, marker=MARKERS[g % len(MARKERS)], ms=6,
                        color=sensor_colour(g), ls=LINE_STYLES[g % len(LINE_STYLES)] if joined else "none",
                        lw=0.8, alpha=0.9, capsize=4, label=label,
                        clip_on=not nonneg)  # a point at 0 shows whole on the axis
        if categorical:
            ax.set_xticks(range(len(labels)), labels)
        elif log_x:
            ax.set_xscale("log")
        if not categorical and np.unique(xpos).size <= 8:
            ax.set_xticks(np.unique(xpos), [f"{v:g}" for v in np.unique(xpos)])
            ax.minorticks_off()
        ax.margins(x=0.15)
        if nonneg:
            top = np.nanmax(np.where(np.isfinite(hi), np.maximum(hi, mean), mean), initial=0.0)
            ax.set_ylim(0.0, max(1.0, float(top)) * 1.08)
        ax.set_xlabel(x or "point")
        ax.set_ylabel(m)
        ax.grid(True, alpha=0.3)
        if k == 0:  # the same series in every panel: one legend
            ax.legend(fontsize="small")
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    runs = agg["runs"]
    fig.suptitle((title + "\n" if title else "") + f"mean over {int(runs.min())}"
                 + (f"-{int(runs.max())}" if runs.max() != runs.min() else "") + f" runs per point, bars: {level_label}",
                 fontsize="medium")
    fig.tight_layout()
    return fig


def _dodge(xpos: np.ndarray, n_series: int, log_x: bool):
    """x -> x shifted for series g of n_series, side by side at each value (equal values do not hide
    one another): a tenth of the smallest spacing between the values apart, in log space on a log axis."""
    u = np.unique(np.log10(xpos) if log_x else xpos)
    step = 0.1 * (float(np.diff(u).min()) if u.size > 1 else 1.0)

    def shift(x: np.ndarray, g: int) -> np.ndarray:
        d = (g - (n_series - 1) / 2.0) * step
        return x * 10.0 ** d if log_x else x + d

    return shift


def _all_metrics(agg: Table) -> list[str]:
    return [c[: -len("_mean")] for c in agg.columns if c.endswith("_mean")]
