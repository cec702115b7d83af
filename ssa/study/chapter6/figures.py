"""Figures of the chapter-6 studies (matplotlib, Agg canvas; no pyplot state).

- :func:`plot_estimation`: Figures 6.2-6.4, the estimation error x - x_hat of one run
  per setting over time; squares where a measurement was taken, circles where not, a
  star at the switching point (the first step at which the estimate is accepted).
- :func:`plot_observed_cells`: Figure 6.7, the element measured at each step (by mode),
  with detection stops (dot: H1 accepted, square: H0 accepted) and accepted estimates.
- :func:`plot_cell_tracks`: Figure 6.8, for chosen cells the actual and updated
  P(X = 1) and the actual state and its estimate.
- :func:`plot_sensitivity`: the kappa x c_e(1) sweep of the 10-cell problem.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ssa.core.integrated import QD, QT, E, T

__all__ = ["plot_cell_tracks", "plot_estimation", "plot_observed_cells", "plot_sensitivity", "save", "write_integrated_figures"]

COLOURS = ("tab:blue", "tab:red", "black")


def save(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG (Agg) and return the path."""
    path = Path(path)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


#: the files ``plot_estimation`` and ``write_integrated_figures`` write into their directory
#: (the sensitivity map only for a study of more than one (kappa, c_e(1)) cell)
ESTIMATION_FIGURES = ("fig6_2.png", "fig6_3.png", "fig6_4.png")
INTEGRATED_FIGURES = ("fig6_7_seed.png", "fig6_8_seed.png", "fig6_7_ce1_1.png", "fig6_8_ce1_1.png", "sensitivity.png")


def plot_estimation(study, outdir) -> list[Path]:
    """fig6_2.png, fig6_3.png, fig6_4.png in ``outdir``: top panel the seed's reading
    (measuring stops for good at the switch), bottom the re-evaluated reading."""
    from ssa.study.chapter6.estimation import SEED_ESTIMATION

    outdir = Path(outdir)
    paths = []
    for fig_id in ("6.2", "6.3", "6.4"):
        idx = [i for i, s in enumerate(SEED_ESTIMATION) if s[0] == fig_id]
        varied = SEED_ESTIMATION[idx[0]][1]
        fig = Figure(figsize=(8.5, 6.5), layout="constrained")
        axes = fig.subplots(2, 1, sharex=True)
        for ax, reading, title in zip(axes, ("once", "reopen"),
                                      ("measuring stops at the switch (the seed's reading)",
                                       "accept-or-measure re-evaluated every step")):
            for c, i in zip(COLOURS, idx):
                ex = study.examples[(i, reading)]
                err = ex.x_true[:, 0] - ex.x_hat[:, 0]
                t = np.arange(err.size)
                m = ex.measured
                ax.plot(t, err, color=c, lw=0.8, alpha=0.7)
                ax.plot(t[m], err[m], "s", color=c, ms=4, mfc=c)
                ax.plot(t[~m][1:], err[~m][1:], "o", color=c, ms=4, mfc="none")
                stop = ex.first_stop
                label = f"{varied} = {SEED_ESTIMATION[i][2]:g}: {int(m.sum())} measurements"
                ax.plot([], [], "-", color=c, label=label)
                if stop >= 0:
                    ax.plot([stop], [err[stop]], "*", color=c, ms=13, mec="k", mew=0.5)
            ax.axhline(0, color="0.6", lw=0.5)
            ax.set_ylabel("x - x_hat")
            ax.set_title(title, fontsize=10)
            ax.legend(fontsize=8, loc="upper right")
        axes[-1].set_xlabel("time step")
        fig.suptitle(f"Figure {fig_id}: estimation error under different {varied} "
                     "(square: measured, circle: not measured, star: switching point)", fontsize=10)
        paths.append(save(fig, outdir / f"fig{fig_id.replace('.', '_')}.png"))
    return paths


def plot_observed_cells(run, path, title: str = "") -> Path:
    """Figure 6.7 for a recorded single run of the 10-cell problem."""
    obs = run.observed[:, 0]
    mode = run.mode[:, 0]
    steps = np.arange(1, obs.size + 1)
    fig = Figure(figsize=(10, 4.8), layout="constrained")
    ax = fig.subplots()
    for md, colour, label in ((0, "tab:blue", "detection look"), (1, "tab:orange", "estimation measurement")):
        sel = mode == md
        ax.plot(steps[sel], obs[sel] + 1, "|", color=colour, ms=7, label=label)
    marks = {(QD, QT): ("o", "tab:green", "detection stop, H1 accepted"),
             (QD, E): ("s", "tab:green", "detection stop, H0 accepted"),
             (QT, T): ("*", "tab:red", "estimate accepted")}
    seen = set()
    for (r, k, el, src, dst, kind) in run.events:
        if kind != "decided" or (src, dst) not in marks:
            continue
        m, c, lab = marks[(src, dst)]
        ax.plot([k], [el + 1], m, color=c, ms=8 if m != "*" else 10, mfc=c if m != "s" else "none", mew=1.5,
                label=None if (src, dst) in seen else lab)
        seen.add((src, dst))
    reo = [(k, el) for (r, k, el, src, dst, kind) in run.events if kind in ("reopened", "lost")]
    if reo:
        k, el = zip(*reo)
        ax.plot(k, np.array(el) + 1, "x", color="0.3", ms=5, label="reopened / lost")
    n_el = run.status.shape[-1]
    ax.set_yticks(range(1, n_el + 1))
    ax.set_ylim(0.3, n_el + 0.7)
    ax.set_xlabel("time step")
    ax.set_ylabel("observed cell")
    ax.set_title(title or "Figure 6.7: observed cell at each time step", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return save(fig, path)


def plot_cell_tracks(run, path, cells=(3, 5, 7, 0), title: str = "", zoom: int | None = 300) -> Path:
    """Figure 6.8: per cell (0-based indices; the seed's cells 4, 6, 8 and 1) the actual
    and updated P(X = 1) (left) and the actual state and its estimate (right); the last
    cell's state panel is limited to the first ``zoom`` steps, as the seed's 6.8(d)."""
    fig = Figure(figsize=(11, 2.4 * len(cells)), layout="constrained")
    axes = fig.subplots(len(cells), 2, squeeze=False)
    steps = np.arange(run.p.shape[0])
    for row, j in enumerate(cells):
        a, b = axes[row]
        actual = np.full(steps.size, 1.0 if run.exists[0, j] else 0.0)
        a.plot(steps, actual, color="tab:blue", label="actual")
        a.plot(steps, run.p[:, 0, j], color="tab:red", label="updated p_hat")
        a.set_ylim(-0.05, 1.05)
        a.set_ylabel(f"cell {j + 1}: P(X = 1)")
        a.legend(fontsize=7, loc="best")
        est = (run.status[:, 0, j] == QT) | (run.status[:, 0, j] == T)
        b.plot(steps, run.x_true[:, 0, j, 0], color="tab:blue", lw=0.9, label="actual x")
        xh = np.where(est, run.x_hat[:, 0, j, 0], np.nan)
        b.plot(steps, xh, color="tab:red", lw=0.9, label="estimate x_hat (once detected)")
        if row == len(cells) - 1 and zoom:
            b.set_xlim(0, min(zoom, steps[-1]))
        b.set_ylabel(f"cell {j + 1}: state")
        b.legend(fontsize=7, loc="best")
    axes[-1][0].set_xlabel("time step")
    axes[-1][1].set_xlabel("time step")
    fig.suptitle(title or "Figure 6.8: actual and updated probability, actual and estimated state", fontsize=10)
    return save(fig, path)


def plot_sensitivity(study, path) -> Path:
    """Heat maps over (kappa, c_e(1)): runs with every element decided, missed
    detections, and accepted estimates per run."""
    t = study.table
    ks = sorted(set(t["kappa"].tolist()))
    cs = sorted(set(t["c_e1"].tolist()))
    fig = Figure(figsize=(12, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (col, label, scale) in zip(axes, (("all_decided_frac", "runs with every element decided [%]", 100.0),
                                              ("missed", "missed detections (of 7)", 1.0),
                                              ("accepted", "accepted estimates per run", 1.0))):
        grid = np.full((len(ks), len(cs)), np.nan)
        for i in range(len(t)):
            grid[ks.index(t["kappa"][i]), cs.index(t["c_e1"][i])] = t[col][i] * scale
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        for a in range(len(ks)):
            for b in range(len(cs)):
                v = grid[a, b]
                ax.text(b, a, f"{v:.3g}", ha="center", va="center", fontsize=8,
                        color="white" if v < np.nanmean(grid) else "black")
        ax.set_xticks(range(len(cs)), [f"{c:g}" for c in cs])
        ax.set_yticks(range(len(ks)), [f"{k:g}" for k in ks])
        ax.set_xlabel("c_e(1)")
        ax.set_ylabel("kappa")
        ax.set_title(label, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(f"10-cell problem: sensitivity to kappa and c_e(1) ({study.runs} runs per cell, {study.steps} steps)",
                 fontsize=10)
    return save(fig, path)


def write_integrated_figures(study, outdir, *, seed: int = 0, steps: int = 500) -> list[Path]:
    """Figures 6.7 and 6.8 for one run of world ``seed`` with the seed's parameters and
    with c_e(1) = c_e(0) = 1 (where estimates can be accepted), and the sensitivity map."""
    from dataclasses import replace

    from ssa.study.chapter6.integrated import SEED_PARAMS, run_example

    outdir = Path(outdir)
    paths = []
    for tag, par, what in (("seed", SEED_PARAMS, "the seed's parameters"),
                           ("ce1_1", replace(SEED_PARAMS, c_e=(1.0, 1.0)), "c_e(1) = 1")):
        run, _ = run_example(seed, par, steps)
        head = f"{what}: kappa = {par.kappa:g}, c_e = ({par.c_e[0]:g}, {par.c_e[1]:g}), world seed {seed}"
        paths.append(plot_observed_cells(run, outdir / f"fig6_7_{tag}.png", title=f"Figure 6.7, {head}"))
        paths.append(plot_cell_tracks(run, outdir / f"fig6_8_{tag}.png", title=f"Figure 6.8, {head}"))
    if len(study.table) > 1:
        paths.append(plot_sensitivity(study, outdir / "sensitivity.png"))
    return paths
