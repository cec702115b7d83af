"""The NEES of the confirmed track-steps in the full scenarios (docs/tracking.md, "Limits").

    python3 docs/studies/tracking/nees_tail.py table      # one run per configuration, the scenario's seed (~1 min)
    python3 docs/studies/tracking/nees_tail.py budget     # 10 seeds, 6 h: unlimited, 8 and 2 looks (~1.5 min)

Each run is recorded to a temporary file and read back with ``ssa.replay.tracking.nees``
(e = state - truth position and velocity, 4 dof); the figures are over the confirmed
track-steps with an object: their median NEES, the share above 100 and the share at or
below chi-square(4)'s 95 % point (9.49). ``budget`` runs ``run_seeds(12, 10)`` (the
tracking study's master seed) on ``leo-meo-mix`` over 6 h on the identity map and prints,
per configuration, the mean over the seeds of the share above 100 with its Student-t
interval, and the per-seed shares.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

TABLE = [  # (label, scenario, overrides)
    ("identity map, unlimited, 2 h", "leo-meo-mix", {"simulation.duration_s": 7200}),
    ("identity map, unlimited, 6 h", "leo-meo-mix", {"simulation.duration_s": 21600}),
    ("identity map, unlimited, 1 day", "leo-meo-mix", {}),
    ("identity map, q = 1e-15, 6 h", "leo-meo-mix", {"simulation.duration_s": 21600, "tracking.process_noise": 1e-15}),
    ("identity map, 8 looks (risk), 6 h", "leo-meo-mix", {"simulation.duration_s": 21600, "tracking.looks_per_step": 8}),
    ("identity map, 2 looks (risk), 6 h", "leo-meo-mix", {"simulation.duration_s": 21600, "tracking.looks_per_step": 2}),
    ("identity map, 2 looks (round-robin), 6 h", "leo-meo-mix",
     {"simulation.duration_s": 21600, "tracking.looks_per_step": 2, "tracking.allocation": "round-robin"}),
    ("Keplerian map, unlimited, 6 h", "leo-meo-mix",
     {"simulation.duration_s": 21600, "belief.transition": "keplerian-advection"}),
    ("Keplerian map, unlimited, 1 day", "leo-meo-mix", {"belief.transition": "keplerian-advection"}),
    ("Keplerian map, q = 1e-15, 6 h", "leo-meo-mix",
     {"simulation.duration_s": 21600, "belief.transition": "keplerian-advection", "tracking.process_noise": 1e-15}),
    ("Keplerian map, 2 looks (risk), 6 h", "leo-meo-mix",
     {"simulation.duration_s": 21600, "belief.transition": "keplerian-advection", "tracking.looks_per_step": 2}),
    ("sbss-paper, 60 s steps, 1 day", "sbss-paper", {"simulation.step_s": 60.0, "simulation.duration_s": 86164.1}),
    ("sbss-paper, 60 s steps, 1 day, q = 1e-15", "sbss-paper",
     {"simulation.step_s": 60.0, "simulation.duration_s": 86164.1, "tracking.process_noise": 1e-15}),
]
BUDGETS = {"unlimited": {}, "8 looks (risk)": {"tracking.looks_per_step": 8},
           "2 looks (risk)": {"tracking.looks_per_step": 2},
           "2 looks (round-robin)": {"tracking.looks_per_step": 2, "tracking.allocation": "round-robin"}}


def confirmed_nees(name: str, overrides: dict, path: Path) -> np.ndarray:
    """NEES (K,) of the confirmed track-steps with an object of one recorded run."""
    from ssa.replay import open_recording
    from ssa.replay.tracking import nees, tracking_data
    from ssa.scenario import load_scenario
    from ssa.sim.run import run_scenario
    from ssa.track.tracks import CONFIRMED

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the scenarios' own warnings are not the point here
        run_scenario(load_scenario(name, {"tracking.enabled": True, **overrides}), record=path, overwrite=True)
        with open_recording(path) as rec:
            data, value = tracking_data(rec), nees(rec).value
    return value[(data.tracks.status == CONFIRMED) & np.isfinite(value)]


def table(tmp: Path) -> None:
    print("| configuration | track-steps | median NEES | NEES > 100 | NEES <= 9.49 |\n| --- | ---: | ---: | ---: | ---: |")
    for label, name, overrides in TABLE:
        x = confirmed_nees(name, overrides, tmp / "run.mcap")
        print(f"| {label} | {x.size:,} | {np.median(x):.2f} | {100 * np.mean(x > 100):.2f} % | "
              f"{100 * np.mean(x <= 9.488):.1f} % |", flush=True)


def budget(tmp: Path) -> None:
    from scipy.stats import t as student_t

    from ssa.core.seeds import run_seeds

    seeds = [int(s) for s in run_seeds(12, 10)]
    for label, overrides in BUDGETS.items():
        shares, steps = [], 0
        for seed in seeds:
            x = confirmed_nees("leo-meo-mix", {"simulation.duration_s": 21600, "simulation.seed": seed, **overrides},
                               tmp / "run.mcap")
            shares.append(100 * np.mean(x > 100) if x.size else np.nan)
            steps += x.size
        v = np.array(shares)
        m, h = np.nanmean(v), student_t.ppf(0.975, len(v) - 1) * np.nanstd(v, ddof=1) / np.sqrt(len(v))
        print(f"{label}: NEES > 100 in {m:.2f} % [{max(m - h, 0):.2f}, {m + h:.2f}] of the confirmed track-steps "
              f"(mean over {len(v)} seeds; per seed {np.round(v, 1).tolist()}; {steps:,} track-steps)", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("table", "budget"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        (table if args.what == "table" else budget)(Path(tmp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
