"""The SBSS headline of Wang (2011) 5.4.4 over many random seeds, and what changes it.

    python3 docs/studies/sbss/study.py [--runs 100] [--seed 12] [--workers 2] [--only NAME ...]

Runs ``sbss-paper`` (2 sidereal days) for each variant below with the same R random
seeds (``ssa.study.run_study``: run r gets ``run_seeds(seed, R)[r]``) and writes, beside
this file:

- ``runs.csv``: one row per (variant, run): the seed, whether both GEO objects end
  decided correctly by every sensor that observed their cell (``geo_all_final_correct``),
  per object the first correct decision [s] and final correct / wrong, errors, looks;
- ``table.md``: per variant, the GEO rate with its Wilson 95 % interval, first-correct
  times per object, off-GEO outcomes and looks spent.

Variants (docs/studies/sbss/README.md explains each):

- ``as-before-60s``: no completion criterion, 60 s steps: the behaviour before the
  criterion existed (the seed's rule with c_obs = gamma J over the whole domain);
- ``completion-{60,30,10}s``: completion criterion 0.02 nats (5.3.5.1), at 60, 30, 10 s;
- ``completion-fov-{60,10}s``: the criterion and c_obs = gamma J with J over the cells
  the sensor sees (a variant beyond the seed).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

VARIANTS = {
    "as-before-60s": {"simulation.step_s": 60.0},
    "completion-60s": {"simulation.step_s": 60.0, "decision.completion_entropy": 0.02},
    "completion-30s": {"simulation.step_s": 30.0, "decision.completion_entropy": 0.02},
    "completion-10s": {"simulation.step_s": 10.0, "decision.completion_entropy": 0.02},
    "completion-fov-60s": {"simulation.step_s": 60.0, "decision.completion_entropy": 0.02,
                           "decision.j_scope": "field-of-regard"},
    "completion-fov-10s": {"simulation.step_s": 10.0, "decision.completion_entropy": 0.02,
                           "decision.j_scope": "field-of-regard"},
}
OBJECTS = {1: "O1 (G, GEO)", 2: "O2 (F, GEO)", 3: "O3 (F, LEO)", 4: "O4 (F, MEO)"}
COLUMNS = ["geo_all_final_correct", "errors", "missed", "false", "misclassified", "observations",
           *(f"o{i}_{m}" for i in OBJECTS for m in ("first_correct_s", "final_correct", "final_wrong"))]


def _hours(values: np.ndarray) -> str:
    v = values[np.isfinite(values)] / 3600.0
    if not len(v):
        return "never"
    q = np.percentile(v, [25, 50, 75])
    return f"{q[1]:.2f} h [{q[0]:.2f}, {q[2]:.2f}] ({len(v)}/{len(values)})"


def table(rows: dict[str, dict[str, np.ndarray]]) -> str:
    from ssa.study.table import count_interval, proportion_interval

    out = ["| variant | runs | both GEO objects correct (Wilson 95 %) | O1 first correct, median [IQR] (runs) | "
           "O2 first correct | O3 / O4 end correct | O3 / O4 end wrong | errors at the end, mean [95 %] | "
           "looks, mean |", "|" + "---|" * 9]
    for name, r in rows.items():
        n = len(r["geo_all_final_correct"])
        rate, _, lo, hi, _ = proportion_interval(r["geo_all_final_correct"])
        err, _, elo, ehi, _ = count_interval(r["errors"])
        ok = " / ".join(f"{int(np.nansum(r[f'o{i}_final_correct']))}" for i in (3, 4))
        wrong = " / ".join(f"{int(np.nansum(r[f'o{i}_final_wrong']))}" for i in (3, 4))
        out.append(f"| {name} | {n} | {int(round(rate * n))}/{n} = {rate:.2f} [{lo:.2f}, {hi:.2f}] | "
                   f"{_hours(r['o1_first_correct_s'])} | {_hours(r['o2_first_correct_s'])} | {ok} | {wrong} | "
                   f"{err:.1f} [{elo:.1f}, {ehi:.1f}] | {np.mean(r['observations']):.0f} |")
    return "\n".join(out)


def main() -> int:
    from ssa.scenario import load_scenario, scenario_with
    from ssa.study import Engine, Table, run_study

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=12, help="master seed of the runs' random seeds")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS), help="run only these variants")
    ap.add_argument("--duration", type=float, default=None, help="override the duration [s] (smoke tests)")
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--from-csv", action="store_true", help="rebuild table.md from the saved runs.csv, running nothing")
    args = ap.parse_args()
    out = Path(args.out)
    engine = Engine.process(args.workers)
    base = load_scenario("sbss-paper")
    if args.duration is not None:
        base = base.with_overrides(duration_s=args.duration)
    runs_csv = out / "runs.csv"
    if args.from_csv:
        saved = Table.read_csv(runs_csv)
        rows = {n: {c: np.asarray(saved[c], dtype=float)[saved["variant"] == n] for c in ["seed", *COLUMNS]}
                for n in VARIANTS if (saved["variant"] == n).any()}
        text = table(rows)
        (out / "table.md").write_text(text + "\n")
        print(text)
        return 0
    old = Table.read_csv(runs_csv) if runs_csv.exists() and args.only else None
    rows: dict[str, dict[str, np.ndarray]] = {}
    if old is not None:  # keep the variants not rerun
        for name in VARIANTS:
            keep = old["variant"] == name
            if keep.any() and name not in args.only:
                rows[name] = {c: np.asarray(old[c], dtype=float)[keep] for c in ["seed", *COLUMNS]}
    for name, change in VARIANTS.items():
        if args.only and name not in args.only:
            continue
        res = run_study(scenario_with(base, change), args.runs, engine=engine, master_seed=args.seed)
        t = res.table
        rows[name] = {c: np.asarray(t[c], dtype=float) for c in ["seed", *COLUMNS]}
        print(f"{name}: {int(np.nansum(rows[name]['geo_all_final_correct']))}/{len(t)} runs with both GEO "
              f"objects correct", file=sys.stderr)
    rows = {n: rows[n] for n in VARIANTS if n in rows}
    cols: dict[str, list] = {"variant": [], "seed": [], **{c: [] for c in COLUMNS}}
    for name, r in rows.items():
        cols["variant"] += [name] * len(r["seed"])
        cols["seed"] += [int(s) for s in r["seed"]]
        for c in COLUMNS:
            cols[c] += [float(x) for x in r[c]]
    Table(cols).write(runs_csv, overwrite=True)
    text = table(rows)
    (out / "table.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
