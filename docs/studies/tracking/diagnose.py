"""Where the false detections in cells crossed by off-GEO objects come from: each one at the
end of a run, by cause.

    python3 docs/studies/tracking/diagnose.py [--runs 5] [--seed 12] [--scenario leo-meo-mix]
                                              [--configs identity/unlimited tracking/unlimited]

Runs the first R seeds of the study (``run_seeds(seed, 20)[:R]``, the same seeds as
study.py) step by step and, for every (sensor, cell) pair counted in ``false_crossed`` at
the end (decided to hold an object, empty now, occupied by an off-GEO object at some step:
README), records:

- ``own``: the sensor looked at the cell itself at some step (else its decision came only
  from its linked neighbours' observations fused into its map; a sensor starts tracks only
  from its own measurements);
- ``track`` / ``confirmed``: the sensor had a track (any status) / a confirmed track whose
  predicted cell was that cell at some step;
- ``present``: an off-GEO object was in the cell at the step the pair was last decided
  "holds an object" (else the decision was wrong when it was made);
- ``carried``: that step, a track's move wrote its belief into the cell (``Tracker.filled``);
  ``left behind`` (the study's measure) is present or carried;
- ``held by a live track at the end``: a live track of the sensor predicts its object in
  that cell at the last step (the track says the object is there; it is not).

Writes ``diagnose.md`` beside this file (counts summed over runs) and prints it.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))
sys.path.insert(0, str(HERE))


def diagnose(scenario: str, config: str, seed: int) -> dict:
    from study import run_scenario

    from ssa.core.outcomes import is_geo
    from ssa.sim.build import build_world
    from ssa.sim.loop import Simulation
    from ssa.track.tracks import CONFIRMED, LOST

    world, _ = build_world(run_scenario(scenario, config, seed))
    sim = Simulation(world)
    S, N = sim.S, sim.N
    geo = is_geo(world.objects.a, world.objects.e)
    own = np.zeros((S, N), dtype=bool)
    track = np.zeros((S, N), dtype=bool)
    conf = np.zeros((S, N), dtype=bool)
    visited = np.zeros(N, dtype=bool)
    decided_at = np.full((S, N), -1, dtype=np.int64)
    present_at_decision = np.zeros((S, N), dtype=bool)
    carried_at_decision = np.zeros((S, N), dtype=bool)
    prev = np.zeros((S, N), dtype=bool)
    for k in range(world.n_steps):
        rec = sim.step(want_record=True)
        for s, st in enumerate(rec.sensors):
            own[s, st.observed] = True
        tr = rec.tracking
        if tr is not None and len(tr.tracks):
            t = tr.tracks
            ok = (t.cell >= 0) & (t.status != LOST)
            track[t.sensor[ok], t.cell[ok]] = True
            c = ok & (t.status == CONFIRMED)
            conf[t.sensor[c], t.cell[c]] = True
        oc = rec.object_cells[~geo]
        here = np.zeros(N, dtype=bool)
        here[oc[oc >= 0]] = True
        visited |= here
        occ = sim.decided & (sim.decision > 0)
        new = occ & ~prev
        decided_at[new] = k
        present_at_decision[new] = here[np.nonzero(new)[1]]
        filled = np.zeros(S * N, dtype=bool)
        if sim.tracker is not None:
            filled[sim.tracker.filled] = True
        carried_at_decision[new] = filled.reshape(S, N)[new]
        prev = occ
    held = np.zeros((S, N), dtype=bool)  # a live track of the sensor predicts its object in the cell at the end
    if tr is not None and len(tr.tracks):
        t = tr.tracks
        ok = (t.cell >= 0) & (t.status != LOST)
        held[t.sensor[ok], t.cell[ok]] = True
    final = rec.object_cells
    now = np.zeros(N, dtype=bool)
    now[final[final >= 0]] = True
    lb = prev & (~now & visited)[None, :]
    s_, c_ = np.nonzero(lb)
    out = {"false in crossed cells": int(lb.sum())}
    keys = {"own": own, "track": track, "confirmed": conf, "present": present_at_decision,
            "carried": carried_at_decision}
    for name, a in keys.items():
        out[name] = int(a[s_, c_].sum())
    out["not own"] = out["false in crossed cells"] - out["own"]
    out["own, no track"] = int((own[s_, c_] & ~track[s_, c_]).sum())
    out["own, tentative only"] = int((own[s_, c_] & track[s_, c_] & ~conf[s_, c_]).sum())
    out["own, confirmed"] = int((own[s_, c_] & conf[s_, c_]).sum())
    out["absent when decided"] = out["false in crossed cells"] - out["present"]
    out["left behind"] = int((present_at_decision | carried_at_decision)[s_, c_].sum())
    out["held by a live track at the end"] = int(held[s_, c_].sum())
    return out


def main() -> int:
    from ssa.core.seeds import run_seeds

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--scenario", default="leo-meo-mix")
    ap.add_argument("--configs", nargs="*", default=["identity/unlimited", "tracking/unlimited"])
    args = ap.parse_args()
    with contextlib.suppress(ImportError):
        import numba

        numba.set_num_threads(1)
    seeds = run_seeds(args.seed, 20)[:args.runs]
    cols = ["false in crossed cells", "not own", "own, no track", "own, tentative only", "own, confirmed",
            "absent when decided", "carried", "left behind", "held by a live track at the end"]
    lines = [(f"False detections in cells crossed by off-GEO objects at the end, {args.scenario}, first {args.runs} "
              f"seeds of the study (master seed {args.seed}), summed over runs; (sensor, cell) pairs."), "",
             "| configuration | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 1)]
    for c in args.configs:
        tot = {k: 0 for k in cols}
        for s in seeds:
            d = diagnose(args.scenario, c, s)
            for k in cols:
                tot[k] += d[k]
        lines.append(f"| {c} | " + " | ".join(str(tot[k]) for k in cols) + " |")
    text = "\n".join(lines) + "\n"
    (HERE / "diagnose.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
