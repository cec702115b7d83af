"""Rebuild the gamma sweep of sbss-paper in docs/studies/ (see docs/studies/README.md).

    python3 docs/studies/sbss_gamma.py [--runs 24] [--workers 2 | --dask-local 2] [--seed 1]

Runs ``sbss-paper`` as it was then (2 sidereal days at 60 s steps, no completion criterion:
:func:`study_scenario`) for gamma = 0.005, 0.01, 0.02, 0.05,
0.1 with the same R seeds at every gamma, through :func:`ssa.study.run_study`, and writes

- ``sbss_gamma_runs.csv``: one row per run (every metric of docs/montecarlo.md);
- ``sbss_gamma_summary.csv``: per gamma, mean / std / 95 % t interval of every metric;
- ``sbss_gamma_series.csv``: J(t) and cumulative observations every ~2 h of every run;
- ``sbss_gamma.png``: errors and observations against gamma; ``sbss_gamma_objects.png``:
  time to first correct decision per object and the GEO success fraction (Wilson 95 %
  interval); ``sbss_gamma_J.png``: mean J(t) per gamma;
- ``sbss_gamma_table.md``: the markdown tables quoted in docs/studies/README.md.
"""

from __future__ import annotations

import argparse
import json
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


def study_scenario():
    """sbss-paper as it was when this study was run: 60 s steps and no completion criterion.

    The built-in scenario has since moved to 10 s steps with ``completion_entropy = 0.02``
    (docs/studies/sbss/); under that criterion a cell is observed whenever in view until it
    is complete, whatever gamma is, so a gamma sweep of today's default comes out flat.
    """
    from ssa.scenario import load_scenario, validate_data

    data = load_scenario("sbss-paper").model_dump(exclude_none=True)
    data["simulation"]["step_s"] = 60.0
    del data["decision"]["completion_entropy"]
    return validate_data(data, "sbss-paper (60 s steps, no completion criterion)")


def main() -> int:
    from ssa.study import Engine, Table, aggregate, plot_metric, run_study

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=24)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--dask-local", type=int, default=None)
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--duration", type=float, default=None, help="override the duration [s] (smoke tests)")
    ap.add_argument("--from-csv", action="store_true", help="redraw figures and tables from the saved CSVs")
    args = ap.parse_args()
    engine = Engine.dask_local(args.dask_local) if args.dask_local else Engine.process(args.workers)
    out = Path(args.out)

    scenario = study_scenario().with_overrides(duration_s=args.duration)
    if args.from_csv:  # figures and tables again from the saved tables, no runs
        t = Table.read_csv(out / "sbss_gamma_runs.csv")
        series = Table.read_csv(out / "sbss_gamma_series.csv")
        info = json.loads((out / "sbss_gamma_run.json").read_text())
    else:
        res = run_study(scenario, args.runs, [f"decision.gamma={GAMMAS}"], master_seed=args.seed, engine=engine,
                        series_points=25, progress=sys.stderr.isatty())
        t, series = res.table, res.series
        ov = res.overhead()
        info = {"runs": len(t), "per_gamma": args.runs, "seed": args.seed, "engine": res.report.engine,
                "wall_s": round(ov["wall_s"], 1), "simulate_mean_s": round(ov["simulate_mean_s"], 3),
                "failed": res.n_failed}
        t.to_csv(out / "sbss_gamma_runs.csv", overwrite=True)
        series.to_csv(out / "sbss_gamma_series.csv", overwrite=True)
        (out / "sbss_gamma_run.json").write_text(json.dumps(info, indent=1) + "\n")
    agg = aggregate(t, ["point", "decision.gamma"], [c for c in t.columns[6:]])
    agg.to_csv(out / "sbss_gamma_summary.csv", overwrite=True)
    plot_metric(agg, ["missed", "false", "misclassified", "observations"], "decision.gamma", out / "sbss_gamma.png",
                title=f"sbss-paper, 2 sidereal days at 60 s steps, {args.runs} runs per gamma (seed {args.seed})",
                overwrite=True)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gammas = agg["decision.gamma"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for k, (oid, name) in enumerate(((1, "O1 (G, GEO)"), (2, "O2 (F, GEO)"), (3, "O3 (F, LEO)"), (4, "O4 (F, MEO)"))):
        med, q1, q3 = [], [], []
        for g in gammas:
            v = t[f"o{oid}_first_correct_s"][(t["decision.gamma"] == g) & (t["status"] == "ok")] / 3600
            v = v[np.isfinite(v)]
            a, b, c = np.quantile(v, [0.25, 0.5, 0.75]) if len(v) else (np.nan,) * 3
            q1.append(a), med.append(b), q3.append(c)
        med, q1, q3 = map(np.array, (med, q1, q3))
        x = gammas * (1 + 0.04 * (k - 1.5))  # small offsets so the bars do not overlap
        ax1.errorbar(x, med, yerr=[med - q1, q3 - med], marker="o", capsize=3, label=name)
    ax1.set_xscale("log"), ax1.set_yscale("log")
    ax1.set_xlabel("decision.gamma"), ax1.set_ylabel("first correct decision [h]")
    ax1.set_title("median and quartiles over the runs where it happened", fontsize="small")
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

    s = series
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

    lines = [f"{info['runs']} runs ({info['per_gamma']} per gamma, master seed {info['seed']}) on {info['engine']}: "
             f"{info['wall_s']:.0f} s wall, mean simulate {info['simulate_mean_s']:.2f} s per run, "
             f"{info['failed']} failed.", ""]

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
    lines += ["", "Time to first correct decision [h]: median over all runs (never = infinity) and share of runs "
              "where it happened within 1 h:", "",
              "| gamma | O1 median | O1 <= 1 h | O2 median | O2 <= 4 h | O4 median | O4 <= 1 h |",
              "|---|---|---|---|---|---|---|"]

    def med(v):
        m = np.median(np.where(np.isfinite(v), v, np.inf))
        return "never" if not np.isfinite(m) else f"{m / 3600:.2f}"

    for g in gammas:
        sel = (t["decision.gamma"] == g) & (t["status"] == "ok")
        o1, o2, o4 = (t[f"o{o}_first_correct_s"][sel] for o in (1, 2, 4))
        lines.append(f"| {g} | {med(o1)} | {np.mean(o1 <= 3600):.2f} | {med(o2)} | {np.mean(o2 <= 4 * 3600):.2f} "
                     f"| {med(o4)} | {np.mean(o4 <= 3600):.2f} |")
    lines += ["", "Per object, end state at its final cell over the sensors that observed it: share of runs with "
              "every observer correct / some observer decided wrong / neither (an observer still undecided, or "
              "no observer):", "",
              "| gamma | O1 | O2 | O3 | O4 |", "|---|---|---|---|---|"]
    for i, g in enumerate(gammas):
        cells = []
        for o in (1, 2, 3, 4):
            ok, wrong = agg[f"o{o}_final_correct_mean"][i], agg[f"o{o}_final_wrong_mean"][i]
            cells.append(f"{ok:.2f} / {wrong:.2f} / {abs(1 - ok - wrong):.2f}")
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
    (out / "sbss_gamma_table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
