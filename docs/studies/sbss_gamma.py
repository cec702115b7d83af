"""Rebuild the gamma sweep of sbss-paper in docs/studies/ (see docs/studies/sbss-gamma.md).

    python3 docs/studies/sbss_gamma.py [--runs 24] [--workers 2 | --dask-local 2] [--seed 1]

Runs ``sbss-paper`` (2 sidereal days at 60 s steps) for gamma = 0.005, 0.01, 0.02, 0.05,
0.1 with the same R seeds at every gamma, through :func:`ssa.study.run_study`, and writes

- ``sbss_gamma_runs.csv``: one row per run (every metric of docs/montecarlo.md);
- ``sbss_gamma_summary.csv``: per gamma, mean / std / 95 % t interval of every metric;
- ``sbss_gamma_series.csv``: J(t) and cumulative observations every ~2 h of every run;
- ``sbss_gamma.png``: errors and observations against gamma; ``sbss_gamma_objects.png``:
  time to first correct decision per object and the GEO success fraction (Wilson 95 %
  interval); ``sbss_gamma_J.png``: mean J(t) per gamma;
- ``sbss_gamma_table.md``: the markdown tables quoted in sbss-gamma.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

GAMMAS = "0.005,0.01,0.02,0.05,0.1"


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score 95 % interval of a binomial proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def main() -> int:
    from ssa.study import Engine, plot_metric, run_study

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=24)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--dask-local", type=int, default=None)
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--duration", type=float, default=None, help="override the duration [s] (smoke tests)")
    args = ap.parse_args()
    engine = Engine.dask_local(args.dask_local) if args.dask_local else Engine.process(args.workers)
    out = Path(args.out)

    from ssa.scenario import load_scenario

    scenario = load_scenario("sbss-paper").with_overrides(duration_s=args.duration)
    res = run_study(scenario, args.runs, [f"decision.gamma={GAMMAS}"], master_seed=args.seed, engine=engine,
                    series_points=25, progress=sys.stderr.isatty())
    t = res.table
    agg = res.aggregate()
    t.to_csv(out / "sbss_gamma_runs.csv")
    agg.to_csv(out / "sbss_gamma_summary.csv")
    res.series.to_csv(out / "sbss_gamma_series.csv")
    plot_metric(agg, ["missed", "false", "misclassified", "observations"], "decision.gamma", out / "sbss_gamma.png",
                title=f"sbss-paper, 2 sidereal days at 60 s steps, {args.runs} runs per gamma (seed {args.seed})")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gammas = agg["decision.gamma"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for oid, name in ((1, "O1 (G, GEO)"), (2, "O2 (F, GEO)"), (3, "O3 (F, LEO)"), (4, "O4 (F, MEO)")):
        m = agg[f"o{oid}_first_correct_s_mean"] / 3600
        lo, hi = agg[f"o{oid}_first_correct_s_lo"] / 3600, agg[f"o{oid}_first_correct_s_hi"] / 3600
        err = np.where(np.isfinite([m - lo, hi - m]), [m - lo, hi - m], 0.0)
        ax1.errorbar(gammas, m, yerr=err, marker="o", capsize=3, label=name)
    ax1.set_xscale("log"), ax1.set_yscale("symlog", linthresh=0.1)
    ax1.set_xlabel("decision.gamma"), ax1.set_ylabel("first correct decision [h] (runs where it happened)")
    ax1.legend(fontsize="small"), ax1.grid(True, alpha=0.3)
    rows = []
    for i, g in enumerate(gammas):
        sel = (t["decision.gamma"] == g) & (t["status"] == "ok")
        v = t["geo_all_final_correct"][sel]
        k, n = int(np.nansum(v)), int(np.isfinite(v).sum())
        lo, hi = wilson(k, n)
        rows.append((g, k, n, lo, hi))
        ax2.errorbar([g], [k / n], yerr=[[k / n - lo], [hi - k / n]], marker="o", capsize=3, color="C0")
    ax2.set_xscale("log"), ax2.set_ylim(-0.05, 1.05)
    ax2.set_xlabel("decision.gamma"), ax2.set_ylabel("fraction of runs")
    ax2.set_title("both GEO objects end decided correctly by every\nsensor that observed their cell (Wilson 95 %)",
                  fontsize="small")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "sbss_gamma_objects.png", dpi=120)
    plt.close(fig)

    s = res.series
    fig, ax = plt.subplots(figsize=(6, 4))
    for g in gammas:
        sel = s["decision.gamma"] == g
        ts = np.unique(s["t_s"][sel])
        mean = [s["J_mean"][sel & (s["t_s"] == k)].mean() for k in ts]
        ax.plot(ts / 3600, mean, marker=".", label=f"gamma={g}")
    ax.set_xlabel("t [h]"), ax.set_ylabel("J (mean over sensors and runs)"), ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out / "sbss_gamma_J.png", dpi=120)
    plt.close(fig)

    ov = res.overhead()
    lines = [f"{len(t)} runs ({args.runs} per gamma, master seed {args.seed}) on {res.report.engine}: "
             f"{ov['wall_s']:.0f} s wall, mean simulate {ov['simulate_mean_s']:.2f} s per run, "
             f"{res.n_failed} failed.", ""]

    def ci(m, i, scale=1.0, digits=3):
        mean, lo, hi, n = (agg[f"{m}_{k}"][i] for k in ("mean", "lo", "hi", "n"))
        if not np.isfinite(mean):
            return "never"
        txt = f"{mean / scale:.{digits}g} [{lo / scale:.{digits}g}, {hi / scale:.{digits}g}]"
        return txt + (f" (n={int(n)})" if n < agg["runs"][i] else "")

    lines += ["| gamma | missed | false | misclassified | observations | decided cells | J(t_f) |",
              "|---|---|---|---|---|---|---|"]
    for i, g in enumerate(gammas):
        lines.append(f"| {g} | {ci('missed', i)} | {ci('false', i)} | {ci('misclassified', i)} | "
                     f"{ci('observations', i, digits=4)} | {ci('decided', i)} | {ci('J_mean', i)} |")
    lines += ["", "Time to first correct decision [h], mean [95 % t interval] over the runs where it happened:", "",
              "| gamma | O1 (G, GEO) | O2 (F, GEO) | O3 (F, LEO) | O4 (F, MEO) | both GEO end correct (Wilson 95 %) |",
              "|---|---|---|---|---|---|"]
    for i, (g, k, n, lo, hi) in enumerate(rows):
        objs = " | ".join(ci(f"o{o}_first_correct_s", i, scale=3600.0) for o in (1, 2, 3, 4))
        lines.append(f"| {g} | {objs} | {k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}] |")
    lines += ["", "Per object, share of runs ending decided correctly at its final cell by every observer:", "",
              "| gamma | O1 | O2 | O3 | O4 |", "|---|---|---|---|---|"]
    for i, g in enumerate(gammas):
        lines.append(f"| {g} | " + " | ".join(f"{agg[f'o{o}_final_correct_mean'][i]:.2f}" for o in (1, 2, 3, 4)) + " |")
    (out / "sbss_gamma_table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
