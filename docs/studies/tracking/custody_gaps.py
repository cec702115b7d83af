"""Where custody is lost: every step an off-GEO object is out of custody after its first
track, by cause, and every track loss, by how it was lost.

    python3 docs/studies/tracking/custody_gaps.py [--runs 20] [--seed 12] [--workers 2]
        [--scenario leo-meo-mix] [--configs tracking/unlimited tracking-orbit/unlimited ...]

Runs the first R seeds of the study (``run_seeds(seed, 20)[:R]``, the same seeds and
scenarios as study.py) step by step. Custody as in the study (``ssa.sim.tracking``: some
live track labelled with the object has it inside its 3-sigma position ellipse). A step
out of custody is counted, per regime (``ssa.catalog.filters.regime_of``), as:

- ``wrong track``: a live track is labelled with the object but has it outside 3 sigma
  (an over-confident or a swapped track), split by the best track's status;
- ``no track``, and then where the object is at the end of the step:
  ``outside the domain``; ``out of view`` (no sensor has it in a field-of-regard cell
  with a clear line of sight: no look could measure it); ``in view, undecided`` (some
  sensor that sees it has not decided its cell: a search look can find it);
  ``in view, decided object`` (every such sensor has decided its cell, one at least
  "holds an object": a track can start there only from a measurement of a look);
  ``in view, decided empty`` (every sensor that sees it has decided its cell empty: on a
  map that does not predict, no search look returns to that cell).

A loss is a track whose status turned lost at a step: ``misses`` (``miss_limit`` looks in a
row found nothing) or, otherwise, ``uncertain or escaped`` (a confirmed track that no
longer knows its cell, or a track whose estimate left every Earth orbit of the domain),
by the track's status before and its owner's sensor (radar: range and bearing; optical:
angles only), and the regime of the object of its last measurement.

Writes ``custody_gaps.md`` beside this file and prints it.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))
sys.path.insert(0, str(HERE))

GAP_CAUSES = ("wrong track, confirmed", "wrong track, tentative", "outside the domain", "out of view",
              "in view, undecided", "in view, decided object", "in view, decided empty")


def regimes(a_km: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Regime names (No,) of semi-major axes [km] and eccentricities, as a catalog's."""
    from orbits.constants import MU_EARTH
    from ssa.catalog.filters import regime_of

    rev_per_day = np.sqrt(MU_EARTH / np.asarray(a_km, dtype=float) ** 3) * 86400.0 / (2.0 * np.pi)
    return regime_of(rev_per_day, e)


def gaps(item: tuple) -> tuple[collections.Counter, collections.Counter, collections.Counter]:
    """One run, ``item = (scenario, config, seed)``: (out-of-custody steps by (regime, cause),
    losses by (regime, status before, how, owner), steps since the first track by regime)."""
    from study import run_scenario

    from orbits.earth import inertial_to_fixed
    from ssa.core.outcomes import is_geo
    from ssa.sim.build import build_world
    from ssa.sim.loop import Simulation
    from ssa.track.looks import visible
    from ssa.track.tracks import CONFIRMED, LOST

    world, _ = build_world(run_scenario(*item))
    sim = Simulation(world)
    s = world.sensors
    ids = np.asarray(world.object_ids)
    order = np.argsort(ids)
    reg = regimes(world.objects.a, world.objects.e)
    off = np.flatnonzero(~is_geo(world.objects.a, world.objects.e))
    optical = ~np.isfinite(sim.tracker.sr)
    ml = world.tracking.miss_limit
    tracked = np.zeros(len(ids), dtype=bool)
    gap, loss, since = collections.Counter(), collections.Counter(), collections.Counter()
    for _ in range(world.n_steps):
        before = sim.tracker.tracks
        was = dict(zip(before.ids.tolist(), before.status.tolist()))
        rec = sim.step()
        tr = sim.tracker.tracks
        for j in np.flatnonzero(tr.status == LOST):
            old = was.get(int(tr.ids[j]), LOST)
            if old == LOST:
                continue
            oid = int(tr.object_id[j])
            r = reg[order[np.searchsorted(ids[order], oid)]] if oid >= 0 else "none"
            how = "misses" if tr.misses[j] >= ml else "uncertain or escaped"
            loss[(r, "confirmed" if old == CONFIRMED else "tentative", how,
                  "optical" if optical[tr.sensor[j]] else "radar")] += 1
        live = tr.status != LOST
        tracked[np.isin(ids, tr.object_id)] = True
        # the step's positions, as its record carries them (inertial, km)
        sensor_r, object_r = rec.sensor_r, rec.object_r
        fov = sim.fields_of_regard(inertial_to_fixed(sensor_r, rec.earth_angle_rad))
        for i in off[tracked[off]]:
            since[reg[i]] += 1
            if rec.tracking.custody[i]:
                continue
            mine = live & (tr.object_id == ids[i])
            c = rec.object_cells[i]
            if mine.any():
                cause = "wrong track, confirmed" if (tr.status[mine] == CONFIRMED).any() else "wrong track, tentative"
            elif c < 0:
                cause = "outside the domain"
            else:
                sees = fov[:, c] & visible(sensor_r, np.broadcast_to(object_r[i], sensor_r.shape),
                                           s.max_range, s.max_half_angle, s.occulting_radius)
                if not sees.any():
                    cause = "out of view"
                elif not sim.decided[sees, c].all():
                    cause = "in view, undecided"
                elif (sim.decision[sees, c] > 0).any():
                    cause = "in view, decided object"
                else:
                    cause = "in view, decided empty"
            gap[(reg[i], cause)] += 1
    return gap, loss, since


def main() -> int:
    from ssa.core.seeds import run_seeds
    from ssa.study.engine import Engine, run_tasks

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--scenario", default="leo-meo-mix")
    ap.add_argument("--configs", nargs="*", default=["tracking/unlimited", "tracking-orbit/unlimited",
                                                     "tracking-keplerian/unlimited"])
    args = ap.parse_args()
    with contextlib.suppress(ImportError):
        import numba

        numba.set_num_threads(1)
    seeds = run_seeds(args.seed, 20)[:args.runs]
    engine = Engine.serial() if args.workers == 1 else Engine.process(args.workers)
    out = [f"Custody gaps on {args.scenario}, first {args.runs} seeds of the study (master seed {args.seed}); "
           "written by custody_gaps.py (its docstring defines the causes).", ""]
    for config in args.configs:
        outcomes, _ = run_tasks(gaps, [(args.scenario, config, s) for s in seeds], engine, desc=config)
        bad = [o for o in outcomes if not o.ok]
        if bad:
            raise RuntimeError(f"{config}: {len(bad)} runs failed; first: {bad[0].error}\n{bad[0].traceback}")
        gap, loss, since = collections.Counter(), collections.Counter(), collections.Counter()
        for o in outcomes:
            gap.update(o.value[0])
            loss.update(o.value[1])
            since.update(o.value[2])
        regs = sorted(since)
        out += [f"## {config}", "", "Steps out of custody after the object's first track, summed over runs, "
                "and their share of those steps:", "",
                "| cause | " + " | ".join(regs) + " | all |", "|---|" + "---|" * (len(regs) + 1)]
        lost_all = sum(gap.values())
        for cause in GAP_CAUSES:
            n = [gap[(r, cause)] for r in regs]
            share = sum(n) / max(lost_all, 1)
            out.append(f"| {cause} | " + " | ".join(str(v) for v in n) + f" | {sum(n)} ({share:.0%}) |")
        n = [sum(gap[(r, c)] for c in GAP_CAUSES) for r in regs]
        out.append("| out of custody | " + " | ".join(f"{v} of {since[r]}" for v, r in zip(n, regs))
                   + f" | {sum(n)} of {sum(since.values())} |")
        out += ["", "Track losses, summed over runs (regime of the track's last measured object):", "",
                "| regime | status before | how | owner | losses |", "|---|---|---|---|---|"]
        for key in sorted(loss):
            out.append("| " + " | ".join(key) + f" | {loss[key]} |")
        out.append("")
    text = "\n".join(out)
    (HERE / "custody_gaps.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
