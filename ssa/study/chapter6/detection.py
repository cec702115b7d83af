"""Tables 6.1-6.3 (seed 6.2.2.3): single-cell sequential detection with c_d(0) = 1,
c_d(1) = 0.3, true X = 1, varying the prior, beta and c_obs.

Each of the nine rows is simulated with its own generator over ``runs`` runs
(:func:`ssa.core.detection.run_sequential_detection`). Reported per row: the thresholds
(:func:`ssa.core.thresholds.one_look_ahead_thresholds`), E[p_hat] at the stop, P(missed
detection) and the mean number of observations, each with a 95 % interval (Student-t
for means, Wilson for the proportion), and the 95 % range of the same figure over
independent 30-run samples (the runs split into batches of ``seed_runs``), which is
what the seed's 30-run figures should be judged against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa.core.detection import OBSERVE, run_sequential_detection
from ssa.core.thresholds import one_look_ahead_thresholds
from ssa.study.chapter6._common import (
    check_runs_seed,
    markdown,
    mean_interval,
    rngs,
    wilson_interval,
)
from ssa.study.table import Table

__all__ = ["SEED_DETECTION", "DetectionStudy", "run_detection_study"]

C_D = (1.0, 0.3)

#: the seed's rows: (table, prior, beta, c_obs, pi_L, pi_U, E[p_hat], P(missed), mean observations)
SEED_DETECTION = (
    ("6.1", 0.2, 0.6, 0.05, 0.0714, 0.9286, 0.7330, 0.1667, 31.7667),
    ("6.1", 0.5, 0.6, 0.05, 0.0714, 0.9286, 0.9151, 0.0333, 33.0667),
    ("6.1", 0.7, 0.6, 0.05, 0.0714, 0.9286, 0.9169, 0.0333, 29.1333),
    ("6.2", 0.5, 0.3, 0.05, 0.0714, 0.9286, 0.9362, 0.0333, 11.0667),
    ("6.2", 0.5, 0.6, 0.05, 0.0714, 0.9286, 0.8854, 0.0667, 35.8000),
    ("6.2", 0.5, 0.8, 0.05, 0.0714, 0.9286, 0.9118, 0.0333, 3.7333),
    ("6.3", 0.5, 0.6, 0.01, 0.0143, 0.9857, 0.9886, 0.0, 51.0000),
    ("6.3", 0.5, 0.6, 0.05, 0.0714, 0.9286, 0.8854, 0.0667, 27.4000),
    ("6.3", 0.5, 0.6, 0.1, 0.1429, 0.8571, 0.7558, 0.1667, 23.6667),
)


@dataclass
class DetectionStudy:
    """The result: ``table`` (one row per setting) and the run settings."""

    table: Table
    runs: int
    seed: int
    seed_runs: int

    def to_csv(self) -> str:
        return self.table.to_csv()

    def to_markdown(self) -> str:
        t = self.table
        head = ["table", "prior", "beta", "c_obs", "pi_L", "pi_U", "E[p_hat] (95% CI)", "seed", f"{self.seed_runs}-run range",
                "P(missed) (95% CI)", "seed", f"{self.seed_runs}-run range", "mean obs. (95% CI)", "seed",
                f"{self.seed_runs}-run range"]
        rows = []
        for i in range(len(t)):
            def ci(name, pct=False, i=i):
                f = 100.0 if pct else 1.0
                return f"{t[name][i] * f:.4g} ({t[name + '_lo'][i] * f:.4g}-{t[name + '_hi'][i] * f:.4g})"

            def rng30(name, seedcol, pct=False, i=i):
                f = 100.0 if pct else 1.0
                inside = t[name + "_seed_inside"][i]
                if inside not in ("yes", "no"):  # fewer than two samples of seed_runs runs
                    return "n/a"
                mark = "" if inside == "yes" else " **outside**"
                return f"{t[name + '_r30_lo'][i] * f:.4g}-{t[name + '_r30_hi'][i] * f:.4g}{' %' if pct else ''}{mark}"

            rows.append([t["table"][i], t["prior"][i], t["beta"][i], t["c_obs"][i], f"{t['pi_L'][i]:.4f}",
                         f"{t['pi_U'][i]:.4f}", ci("mean_p_hat"), f"{t['seed_mean_p_hat'][i]:.4f}",
                         rng30("mean_p_hat", "seed_mean_p_hat"),
                         ci("p_missed", True) + " %", f"{100 * t['seed_p_missed'][i]:.2f} %",
                         rng30("p_missed", "seed_p_missed", True), ci("mean_observations"),
                         f"{t['seed_mean_observations'][i]:.2f}", rng30("mean_observations", "seed_mean_observations")])
        text = (f"Tables 6.1-6.3: single-cell sequential detection, c_d = (1, 0.3), true X = 1; {self.runs} runs per row "
                f"(seed {self.seed}); the seed used 30. '{self.seed_runs}-run range': the central 95 % of the figure over "
                f"independent {self.seed_runs}-run samples"
                + (f" (n/a: fewer than 2 x {self.seed_runs} runs)" if self.runs < 2 * self.seed_runs else "")
                + ".\n\n")
        return text + markdown(head, rows)


def run_detection_study(runs: int = 10_000, seed: int = 0, *, seed_runs: int = 30, max_steps: int = 100_000) -> DetectionStudy:
    """Simulate every row of Tables 6.1-6.3 over ``runs`` runs (see the module docstring)."""
    check_runs_seed(runs, seed)
    if isinstance(seed_runs, bool) or not isinstance(seed_runs, (int, np.integer)) or seed_runs < 1:
        raise ValueError(f"seed_runs must be a positive integer; got {seed_runs!r}")
    gens = rngs(seed, len(SEED_DETECTION))
    rows = []
    for (tab, prior, beta, c_obs, s_lo, s_hi, s_p, s_miss, s_obs), g in zip(SEED_DETECTION, gens):
        res = run_sequential_detection(prior, beta, c_obs, runs, g, c_d=C_D, max_steps=max_steps)
        pi_l, pi_u = one_look_ahead_thresholds(beta, c_obs, *C_D)
        decided = res.decision != OBSERVE
        miss = res.missed
        m_p = mean_interval(res.p_hat)
        m_p = (m_p[0], max(m_p[1], 0.0), min(m_p[2], 1.0))  # a mean of probabilities: the interval within [0, 1]
        m_miss = wilson_interval(int(miss.sum()), runs)
        m_obs = mean_interval(res.observations.astype(np.float64))
        row = dict(table=tab, prior=prior, beta=beta, c_obs=c_obs, pi_L=pi_l, pi_U=pi_u,
                   mean_p_hat=m_p[0], p_missed=m_miss[0], mean_observations=m_obs[0],
                   mean_p_hat_lo=m_p[1], mean_p_hat_hi=m_p[2], p_missed_lo=m_miss[1], p_missed_hi=m_miss[2],
                   mean_observations_lo=m_obs[1], mean_observations_hi=m_obs[2],
                   runs=runs, undecided=int((~decided).sum()),
                   seed_pi_L=s_lo, seed_pi_U=s_hi, seed_mean_p_hat=s_p, seed_p_missed=s_miss, seed_mean_observations=s_obs)
        nb = runs // seed_runs
        for name, vals, sval in (("mean_p_hat", res.p_hat, s_p), ("p_missed", miss.astype(np.float64), s_miss),
                                 ("mean_observations", res.observations.astype(np.float64), s_obs)):
            if nb >= 2:
                batch = vals[: nb * seed_runs].reshape(nb, seed_runs).mean(axis=1)
                lo, hi = np.quantile(batch, [0.025, 0.975])
                row[name + "_r30_lo"], row[name + "_r30_hi"] = float(lo), float(hi)
                row[name + "_seed_inside"] = "yes" if lo - 1e-12 <= sval <= hi + 1e-12 else "no"
            else:
                row[name + "_r30_lo"] = row[name + "_r30_hi"] = float("nan")
                row[name + "_seed_inside"] = ""
        rows.append(row)
    return DetectionStudy(table=Table.from_rows(rows), runs=runs, seed=seed, seed_runs=seed_runs)
