"""Metric against a swept parameter, with interval error bars (matplotlib, Agg backend)."""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from ssa.study.table import Table


def _numeric(values: np.ndarray) -> bool:
    return values.dtype.kind in "if"


def plot_metric(agg: Table, metrics: str | Sequence[str], x: str | None, path: str | os.PathLike, *,
                title: str = "", level_label: str = "95 % interval") -> None:
    """Plot each metric's ``<m>_mean`` against column ``x`` of an aggregate table, with
    error bars from ``<m>_lo`` to ``<m>_hi``; one panel per metric, one line per value
    of the other sweep columns. ``x`` None (no sweep): the points are placed at 0..P-1.
    A numeric positive ``x`` spanning a factor >= 20 gets a log axis. Written to ``path``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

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
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 3.6 * nrows), squeeze=False)
    groups: dict[tuple, list[int]] = {}
    for i in range(len(agg)):
        groups.setdefault(tuple(agg[c][i] for c in others), []).append(i)
    for k, m in enumerate(metrics):
        ax = axes[k // ncols][k % ncols]
        mean, lo, hi = agg[f"{m}_mean"], agg[f"{m}_lo"], agg[f"{m}_hi"]
        for key, idx in groups.items():
            idx = np.array(idx)
            order = idx[np.argsort(xpos[idx], kind="stable")]
            err = np.vstack([mean[order] - lo[order], hi[order] - mean[order]])
            err = np.where(np.isfinite(err), err, 0.0)
            label = ", ".join(f"{c}={v}" for c, v in zip(others, key)) or None
            ax.errorbar(xpos[order], mean[order], yerr=err, marker="o", capsize=3, label=label)
        if categorical:
            ax.set_xticks(range(len(labels)), labels)
        elif np.all(xpos > 0) and xpos.max() / xpos.min() >= 20:
            ax.set_xscale("log")
        ax.set_xlabel(x or "point")
        ax.set_ylabel(m)
        ax.grid(True, alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize="small")
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    runs = agg["runs"]
    fig.suptitle((title + "\n" if title else "") + f"mean over {int(runs.min())}"
                 + (f"-{int(runs.max())}" if runs.max() != runs.min() else "") + f" runs per point, bars: {level_label}",
                 fontsize="medium")
    fig.tight_layout()
    from pathlib import Path

    from ssa.study.table import temp_path

    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    tmp = temp_path(path)
    try:
        fig.savefig(tmp, dpi=120, format=fmt)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def _all_metrics(agg: Table) -> list[str]:
    return [c[: -len("_mean")] for c in agg.columns if c.endswith("_mean")]
