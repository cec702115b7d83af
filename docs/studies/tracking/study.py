"""Search and track in orbit (Wang (2011) chapter 6 applied to SSA) over many random seeds.

    python3 docs/studies/tracking/study.py [--runs 20] [--seed 12] [--workers 1] [--only SCENARIO ...]
    python3 docs/studies/tracking/study.py --from-csv      # rebuild table.md and the figure, running nothing

Runs every configuration below on ``leo-meo-mix`` (1 sidereal day, 60 s steps) and
``sbss-paper`` (2 sidereal days at **60 s** steps, not its default 10 s: see the README),
and the unlimited-budget identity, keplerian and tracking on ``sbss-paper-10s`` (its 10 s default),
with the same R random seeds (run r gets ``ssa.core.seeds.run_seeds(seed, R)[r]`` in every
configuration, so differences are paired) and writes, beside this file:

- ``runs.csv``: one row per (scenario, configuration, run) with the measures of
  :func:`measure_run` (errors at the end, off-GEO false detections left behind, GEO-cell
  errors, custody, RMSE, looks);
- ``objects.csv``: per tracked configuration, run and off-GEO object: its orbit, first
  track and custody fraction;
- ``series.csv``: missed, false and misclassified summed over sensors every ``SERIES_EVERY``
  steps (``t_s``: the step's time), mean and standard deviation over the runs;
- ``table.md`` and ``errors_over_time.png``: means over seeds with 95 % intervals, paired
  differences against identity, the left-behind ratio, risk against round-robin.

Configurations (models x budgets): ``identity`` (the seed), ``keplerian`` (the
keplerian-advection transition), ``tracking`` (identity transition, ``[tracking]``
enabled), ``tracking-orbit`` (the same with ``look_horizon = "orbit"``), each with looks
per step unlimited, 8 and 2 (risk allocation); and both tracking models at 8 and 2 looks
with round-robin allocation. Nothing is tuned: every other ``[tracking]`` parameter keeps
its default.

:func:`measure_run` is also what ``tests/sim/test_tracking_acceptance.py`` runs.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

SCENARIOS = {
    "leo-meo-mix": {},  # its own 60 s step, 1 sidereal day
    "sbss-paper": {"simulation.step_s": 60.0},  # 2 sidereal days; 60 s instead of its 10 s default
    "sbss-paper-10s": {},  # sbss-paper as built in (10 s): a subset of the configurations (README)
}
#: the built-in scenario each study scenario starts from
BASE = {"sbss-paper-10s": "sbss-paper"}
#: configurations run on a scenario when not all of them (the 10 s runs are 6 times longer)
SCENARIO_CONFIGS = {"sbss-paper-10s": ("identity/unlimited", "keplerian/unlimited", "tracking/unlimited",
                                      "tracking-orbit/unlimited", "tracking-keplerian/unlimited")}
MODELS = {
    "identity": {},
    "keplerian": {"belief.transition": "keplerian-advection"},
    "tracking": {"tracking.enabled": True},
    "tracking-orbit": {"tracking.enabled": True, "tracking.look_horizon": "orbit"},
    # tracks on a map that predicts with the Keplerian-advection transition (not the seed's identity)
    "tracking-keplerian": {"tracking.enabled": True, "belief.transition": "keplerian-advection"},
}
BUDGETS = {"unlimited": None, "8": 8, "2": 2}


def configurations() -> dict[str, dict]:
    """Configuration name -> scenario overrides, in table order."""
    out = {}
    for b, n in BUDGETS.items():
        for m, change in MODELS.items():
            c = dict(change)
            if n is not None:
                c["tracking.looks_per_step"] = n
            out[f"{m}/{b}"] = c
    for m in ("tracking", "tracking-orbit", "tracking-keplerian"):
        for b in ("8", "2"):
            out[f"{m}/{b}/round-robin"] = {**MODELS[m], "tracking.looks_per_step": BUDGETS[b],
                                           "tracking.allocation": "round-robin"}
    return out


CONFIGS = configurations()
SERIES_EVERY = 20  # steps between the samples of the error series
#: the per-run measures of :func:`measure_run`, in runs.csv order
MEASURES = (
    "errors", "missed", "false", "misclassified", "errors_per_sensor",
    "left_behind", "left_behind_cells", "left_behind_per_sensor", "false_crossed", "false_elsewhere",
    "geo_errors", "offgeo_objects", "offgeo_tracked", "custody_mean", "custody_min", "custody_pooled",
    "custody_ge80", "rmse_mean_km", "rmse_median_km", "search_looks", "track_looks", "tracks_mean",
    "tracks_end", "max_tracks", "diverged", "diverged_step", "wall_s",
)


def run_scenario(name: str, config: str, seed: int):
    """The validated scenario of one run."""
    from ssa.scenario import load_scenario, scenario_with

    return scenario_with(load_scenario(BASE.get(name, name)),
                         {**SCENARIOS[name], **CONFIGS[config], "simulation.seed": int(seed)})


def offgeo_visited(world) -> tuple[np.ndarray, np.ndarray]:
    """(geo (No,) bool, visited (N,) bool): which objects are geosynchronous, and which cells
    some off-GEO object occupied at some step of the run (its cell at each step t_k, from
    ``world.objects`` propagated like the loop does)."""
    from orbits.constants import OMEGA_EARTH
    from orbits.earth import inertial_to_fixed
    from ssa.core.outcomes import is_geo

    geo = is_geo(world.objects.a, world.objects.e)
    visited = np.zeros(world.grid.n_cells, dtype=bool)
    off = ~geo
    for t in world.times():
        r, _ = world.object_states(float(t))
        c = world.grid.cell_of(inertial_to_fixed(r[off], world.theta0 + OMEGA_EARTH * t))
        visited[c[c >= 0]] = True
    return geo, visited


#: a run whose track table (tentative, confirmed and last step's lost) grows beyond this is
#: stopped and counted as diverged (README: a look at a cell holding several objects
#: measures them all, the unassociated ones start new tracks, each gets a look: the table
#: multiplies every step). A healthy leo-meo-mix run holds under 200 tracks.
TRACK_CAP = 1000


def _simulate_capped(world):
    """``ssa.sim.loop.simulate`` (no recording) stopped after the step at which the track
    table holds more than :data:`TRACK_CAP` tracks; returns (result, that step or -1, the
    largest track table seen, left (S, N) bool).

    ``left``: per (sensor, cell), whether the step its map last turned to "holds an object"
    (decided, class F or G) had an off-GEO object in the cell, or a track's move put the
    belief there (``Tracker.filled``): such a decision, stale at the end, is one an object
    (or a track following it) left behind."""
    import time

    from ssa.core.belief import probabilities
    from ssa.sim.loop import METRIC_NAMES, Simulation, SimulationResult

    sim = Simulation(world)
    T, S = world.n_steps, len(world.sensors)
    store = {n: np.zeros((T, S)) for n in METRIC_NAMES}
    totals = None
    if sim.tracker is not None:
        from ssa.sim.tracking_totals import TrackingTotals

        totals = TrackingTotals(T, S, world.object_ids)
    from ssa.core.outcomes import is_geo

    off = ~is_geo(world.objects.a, world.objects.e)
    N = sim.N
    prev = np.zeros((S, N), dtype=bool)
    left = np.zeros((S, N), dtype=bool)
    t0 = time.perf_counter()
    diverged, biggest, k = -1, 0, 0
    for k in range(T):
        rec = sim.step()
        says = sim.decided & (sim.decision > 0)
        new = says & ~prev
        if new.any():
            here = np.zeros(N, dtype=bool)
            oc = rec.object_cells[off]
            here[oc[oc >= 0]] = True
            cause = np.broadcast_to(here, (S, N)).copy()
            if sim.tracker is not None:
                cause.reshape(-1)[sim.tracker.filled] = True
            left[new] = cause[new]
        prev = says
        for n in METRIC_NAMES:
            store[n][k] = getattr(rec.metrics, n)
        if totals is not None:
            totals.add(k, rec.t_s, rec.tracking)
            biggest = max(biggest, len(sim.tracker.tracks))
            if len(sim.tracker.tracks) > TRACK_CAP:
                diverged = k
                break
    n = k + 1
    res = SimulationResult(
        t_s=world.times()[:n], sensor_ids=world.sensors.ids.copy(), metrics={a: v[:n] for a, v in store.items()},
        shared_cells=np.zeros(n, np.int64), outcomes=[], interrupted=diverged >= 0,
        wall_time_s=time.perf_counter() - t0, final_probabilities=probabilities(sim.logp).reshape(S, sim.N, sim.K),
        final_decided=sim.decided.copy(), final_decision=sim.decision.copy(), final_n_obs=sim.n_obs,
        final_object_cells=sim.last_object_cells.copy(), first_correct_by_sensor=sim.times.first_correct_by.copy(),
        extra={"tracking": totals.as_dict()} if totals is not None else {})
    return res, diverged, biggest, left


def measure_run(item: tuple) -> dict:
    """One run: ``item = (scenario name, configuration name, seed)``. Returns a dict with
    the scalar :data:`MEASURES`, ``"series"`` (errors summed over sensors every
    :data:`SERIES_EVERY` steps, (n, 4): step, missed, false, misclassified) and ``"objects"``
    (per off-GEO object: id, a [km], e, first track [s], custody fraction; tracked runs only).

    At the end of the run (after its last step), over the sensors' own maps:

    - ``missed``, ``false``, ``misclassified``, ``errors``: the loop's counts summed over sensors;
      ``errors_per_sensor`` is their sum divided by the number of sensors;
    - ``false_crossed``: (sensor, cell) pairs decided to hold an object (class F or G) where the
      cell is empty now and some off-GEO object occupied it at some step of the run (summed over
      sensors); ``false_elsewhere`` = ``false`` - ``false_crossed``;
    - ``left_behind``: those of ``false_crossed`` whose decision was made while an off-GEO object
      was in the cell, or was put there by a track's move (``left`` of :func:`_simulate_capped`):
      the others are false alarms made in an empty cell, which no object left behind
      (``left_behind_cells`` counts distinct cells, ``left_behind_per_sensor`` the mean over sensors);
    - ``geo_errors``: (sensor, cell) pairs at the GEO objects' final cells decided wrongly
      (empty, or the other class than the cell's truth);
    - custody, per off-GEO object with a first track: custody_steps / steps_since_first_track
      (``ssa.sim.tracking``: some live track of it within 3 sigma); ``custody_mean`` over those
      objects, ``custody_min``, ``custody_pooled`` (sums of steps), ``custody_ge80`` the
      fraction of them at >= 0.8; ``offgeo_tracked`` how many had a first track;
    - ``rmse_mean_km`` / ``rmse_median_km``: mean / median over steps of the per-step RMSE of
      the confirmed tracks' positions;
    - ``search_looks`` / ``track_looks``: all sensors' looks at cells / track measurements.
    """
    from ssa.core.outcomes import truth_of_cells
    from ssa.sim.build import build_world

    name, config, seed = item
    world, _ = build_world(run_scenario(name, config, seed))
    res, diverged_step, max_tracks, left = _simulate_capped(world)
    m = res.metrics
    S = len(res.sensor_ids)
    geo, visited = offgeo_visited(world)
    truth, _ = truth_of_cells(res.final_object_cells, world.object_ids, world.object_labels, world.grid.n_cells)
    out = {k: math.nan for k in MEASURES}
    out.update(diverged=float(diverged_step >= 0), diverged_step=float(diverged_step), max_tracks=float(max_tracks))
    out["wall_s"] = float(res.wall_time_s)
    if diverged_step >= 0:  # the run did not finish: no end-of-run measure is defined
        out["series"] = np.empty((0, 4))
        out["objects"] = np.empty((0, 5))
        out["step_s"] = float(world.step_s)
        return out
    missed, false, miscls = (float(m[k][-1].sum()) for k in ("missed", "false", "misclassified"))
    out.update(missed=missed, false=false, misclassified=miscls, errors=missed + false + miscls)
    out["errors_per_sensor"] = out["errors"] / S
    says_object = res.final_decided & (res.final_decision > 0)  # (S, N)
    crossed = says_object & ((truth == 0) & visited)[None, :]
    lb = crossed & left
    out.update(left_behind=float(lb.sum()), left_behind_cells=float(lb.any(axis=0).sum()),
               left_behind_per_sensor=float(lb.sum()) / S, false_crossed=float(crossed.sum()),
               false_elsewhere=false - float(crossed.sum()))
    gc = np.unique(res.final_object_cells[geo & (res.final_object_cells >= 0)])
    wrong = res.final_decided[:, gc] & (res.final_decision[:, gc] != truth[gc][None, :])
    out["geo_errors"] = float(wrong.sum())
    out["offgeo_objects"] = float((~geo).sum())
    objects = np.empty((0, 5))
    tr = res.extra.get("tracking")
    if tr is None:
        out.update(search_looks=float(m["n_obs_total"][-1].sum()), track_looks=0.0)
    else:
        out.update(search_looks=float(tr["search_looks"].sum()), track_looks=float(tr["track_looks"].sum()),
                   tracks_mean=float(tr["n_tracks"].sum(axis=1).mean()), tracks_end=float(tr["n_tracks"][-1].sum()))
        rm = tr["rmse_km"][np.isfinite(tr["rmse_km"])]
        if len(rm):
            out.update(rmse_mean_km=float(rm.mean()), rmse_median_km=float(np.median(rm)))
        since, cust = tr["steps_since_first_track"][~geo], tr["custody_steps"][~geo]
        first = tr["first_track_s"][~geo]
        has = since > 0
        frac = np.where(has, cust / np.maximum(since, 1), np.nan)
        out["offgeo_tracked"] = float(has.sum())
        if has.any():
            out.update(custody_mean=float(frac[has].mean()), custody_min=float(frac[has].min()),
                       custody_pooled=float(cust[has].sum() / since[has].sum()),
                       custody_ge80=float((frac[has] >= 0.8).mean()))
        objects = np.column_stack([world.object_ids[~geo], world.objects.a[~geo], world.objects.e[~geo], first,
                                   frac]).astype(float)
    k = np.arange(0, res.n_steps, SERIES_EVERY)
    if k[-1] != res.n_steps - 1:
        k = np.append(k, res.n_steps - 1)
    series = np.column_stack([k, *(m[n][k].sum(axis=1) for n in ("missed", "false", "misclassified"))]).astype(float)
    out["series"] = series
    out["step_s"] = float(world.step_s)
    out["objects"] = objects
    return out


def measure_many(items: list[tuple], workers: int = 1, progress: bool = False) -> list[dict]:
    """:func:`measure_run` over ``items`` on the project's study engine (serial in this process
    with numba on one thread for ``workers == 1``, a process pool otherwise); in item order."""
    from ssa.study.engine import Engine, run_tasks

    if workers == 1:
        with contextlib.suppress(ImportError):
            import numba

            numba.set_num_threads(1)
        engine = Engine.serial()
    else:
        engine = Engine.process(workers)
    outcomes, _ = run_tasks(measure_run, items, engine, progress=progress, desc="tracking study")
    bad = [o for o in outcomes if not o.ok]
    if bad:
        raise RuntimeError(f"{len(bad)} runs failed; first: {bad[0].error}\n{bad[0].traceback}")
    return [o.value for o in outcomes]


# -- statistics -------------------------------------------------------------------------

def mean_t(v) -> tuple[float, float, float, int]:
    """(mean, low, high, n) with the Student-t 95 % interval of the mean over the finite values."""
    from ssa.study.table import t_interval

    mean, _, lo, hi, n = t_interval(np.asarray(v, dtype=float))
    return mean, lo, hi, n


def finite_pairs(a, b) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (a[r], b[r]) where both are finite (runs that finished in both configurations)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    return a[ok], b[ok]


def ratio_of_means(num, den, resamples: int = 4000, seed: int = 0) -> tuple[float, float, float]:
    """mean(num) / mean(den) over paired runs, with a paired percentile-bootstrap 95 % interval
    (runs resampled with replacement, the same resample for both; a resample whose mean
    denominator is 0 gives +inf)."""
    num, den = finite_pairs(num, den)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(num), size=(resamples, len(num)))
    n_, d_ = num[idx].mean(axis=1), den[idx].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(d_ > 0, n_ / np.where(d_ > 0, d_, 1), np.inf)
    est = num.mean() / den.mean() if den.mean() > 0 else math.inf
    return float(est), float(np.percentile(r, 2.5, method="lower")), float(np.percentile(r, 97.5, method="higher"))


def sign_test(a, b) -> tuple[int, int, int, float]:
    """Paired one-sided sign test of 'a < b': (runs with a < b, a > b, ties, p-value), ties dropped."""
    from scipy.stats import binomtest

    a, b = finite_pairs(a, b)
    less, more = int((a < b).sum()), int((a > b).sum())
    p = binomtest(less, less + more, 0.5, alternative="greater").pvalue if less + more else 1.0
    return less, more, int((a == b).sum()), float(p)


def paired_t(a, b) -> tuple[float, float, float, float]:
    """Paired a - b: (mean, t 95 % low, high, one-sided p of 'mean(a - b) < 0')."""
    from scipy.stats import ttest_rel

    a, b = finite_pairs(a, b)
    d = a - b
    mean, lo, hi, _ = mean_t(d)
    if np.ptp(d) == 0:
        return mean, lo, hi, (0.0 if mean < 0 else 1.0)
    return mean, lo, hi, float(ttest_rel(a, b, alternative="less").pvalue)


# -- output -----------------------------------------------------------------------------

def _fmt(x: float, digits: int = 1) -> str:
    if np.isposinf(x):
        return "inf"
    return "-" if not np.isfinite(x) else f"{x:.{digits}f}"


def _ci(v, digits: int = 1) -> str:
    mean, lo, hi, n = mean_t(v)
    if n == 0:
        return "-"
    if n == 1 or not np.isfinite(lo):
        return _fmt(mean, digits)
    return f"{_fmt(mean, digits)} [{_fmt(lo, digits)}, {_fmt(hi, digits)}]"


def _col(runs, scenario: str, config: str, name: str) -> np.ndarray:
    sel = (runs["scenario"] == scenario) & (runs["config"] == config)
    order = np.argsort(np.asarray(runs["run"])[sel], kind="stable")
    return np.asarray(runs[name], dtype=float)[sel][order]


def tables(runs) -> str:
    """table.md from the per-run table (a ``ssa.study.Table`` of runs.csv)."""
    out = [("Means over seeds with Student-t 95 % intervals [low, high], over the runs that finished (a diverged "
            "run, stopped when its track table passed TRACK_CAP tracks, has no end-of-run measures); paired "
            "differences over the seeds finished in both configurations; "
            "errors and left-behind counts are (sensor, cell) pairs summed over sensors at the end of the run. "
            "Definitions: `docs/studies/tracking/README.md`."), ""]
    for sc in SCENARIOS:
        present = [c for c in CONFIGS if ((runs["scenario"] == sc) & (runs["config"] == c)).any()]
        if not present:
            continue
        n = len(_col(runs, sc, present[0], "seed"))
        out += [f"## {sc} ({n} seeds)", "",
                ("| configuration | diverged runs | errors (sum) | per sensor | missed | false | misclassified "
                 "| off-GEO left behind | false in crossed cells | GEO-cell errors | custody (mean over objects) "
                 "| off-GEO tracked | RMSE median [km] | search looks | track looks |"), "|" + "---|" * 15]
        for c in present:
            def g(k, sc=sc, c=c):
                return _col(runs, sc, c, k)

            dv = g("diverged")
            out.append(f"| {c} | {int(np.nansum(dv))}/{len(dv)} | {_ci(g('errors'))} | "
                       f"{_ci(g('errors_per_sensor'), 2)} | {_ci(g('missed'))} | {_ci(g('false'))} | "
                       f"{_ci(g('misclassified'))} | {_ci(g('left_behind'))} | {_ci(g('false_crossed'))} | "
                       f"{_ci(g('geo_errors'), 2)} | {_ci(g('custody_mean'), 3)} | "
                       f"{_ci(g('offgeo_tracked'))} / {_fmt(np.nanmean(g('offgeo_objects')), 0)} | "
                       f"{_ci(g('rmse_median_km'))} | {_ci(g('search_looks'), 0)} | {_ci(g('track_looks'), 0)} |")
        out += ["", (f"Paired against identity at the same budget ({sc}): mean difference [t 95 %]; left-behind "
                     "ratio = mean(identity) / mean(model) with a paired percentile-bootstrap 95 % interval."), "",
                ("| model - identity | budget | errors | false | off-GEO left behind | GEO-cell errors "
                 "| left-behind ratio identity / model | crossed-cell false ratio |"), "|" + "---|" * 8]
        for b in BUDGETS:
            base = f"identity/{b}"
            if base not in present:
                continue
            for m_ in [m for m in MODELS if m != "identity"]:
                c = f"{m_}/{b}"
                if c not in present:
                    continue
                d = {k: paired_t(_col(runs, sc, c, k), _col(runs, sc, base, k)) for k in
                     ("errors", "false", "left_behind", "geo_errors")}
                r, lo, hi = ratio_of_means(_col(runs, sc, base, "left_behind"), _col(runs, sc, c, "left_behind"))
                rc = ratio_of_means(_col(runs, sc, base, "false_crossed"), _col(runs, sc, c, "false_crossed"))
                cells = " | ".join(f"{_fmt(v[0], 2)} [{_fmt(v[1], 2)}, {_fmt(v[2], 2)}]" for v in d.values())
                out.append(f"| {m_} | {b} | {cells} | {_fmt(r, 2)} [{_fmt(lo, 2)}, {_fmt(hi, 2)}] | "
                           f"{_fmt(rc[0], 2)} [{_fmt(rc[1], 2)}, {_fmt(rc[2], 2)}] |")
        rr = [(f"{m_} {b}", f"{m_}/{b}", f"{m_}/{b}/round-robin") for m_ in MODELS if m_.startswith("tracking")
              for b in ("8", "2")]
        rr = [x for x in rr if x[1] in present and x[2] in present]
        if rr:
            out += ["", (f"Risk against round-robin allocation, tracking on ({sc}): errors at the end, paired "
                         "(risk - round-robin) with t 95 %, one-sided paired t p-value of 'risk < round-robin', and "
                         "the one-sided sign test (runs risk fewer / more / tied, p)."), "",
                    "| model, budget | risk errors | round-robin errors | risk - round-robin | paired t p | sign test |",
                    "|---|---|---|---|---|---|"]
            for b, risk, robin in rr:
                a, bb = _col(runs, sc, risk, "errors"), _col(runs, sc, robin, "errors")
                mean, lo, hi, p = paired_t(a, bb)
                less, more, ties, ps = sign_test(a, bb)
                out.append(f"| {b} | {_ci(a)} | {_ci(bb)} | {_fmt(mean, 2)} [{_fmt(lo, 2)}, {_fmt(hi, 2)}] | "
                           f"{p:.3g} | {less} / {more} / {ties}, p = {ps:.3g} |")
        out.append("")
    return "\n".join(out)


def series_summary(rows: list[dict]) -> list[dict]:
    """Per (scenario, configuration, t_s) over the runs: n, the mean and standard deviation
    (ddof 1) of the errors, and the means of missed, false and misclassified."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["config"], r["t_s"]), []).append(r)
    out = []
    for (sc, c, t), g in groups.items():
        e = np.array([x["missed"] + x["false"] + x["misclassified"] for x in g], dtype=float)
        out.append({"scenario": sc, "config": c, "t_s": t, "n": len(g), "errors_mean": float(e.mean()),
                    "errors_sd": float(e.std(ddof=1)) if len(e) > 1 else 0.0,
                    **{f"{k}_mean": float(np.mean([x[k] for x in g])) for k in ("missed", "false", "misclassified")}})
    return out


def figure(series, path: Path) -> None:
    """Errors (sum over sensors) against time: mean over seeds, 95 % t band; one panel per
    (scenario, budget unlimited / 2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.stats import t as student_t

    scen = [s for s in SCENARIOS if (series["scenario"] == s).any()]
    fig, axes = plt.subplots(len(scen), 2, figsize=(11, 3.6 * len(scen)), squeeze=False, sharey="row")
    colours = {"identity": "#0072B2", "keplerian": "#009E73", "tracking": "#D55E00", "tracking-orbit": "#CC79A7",
               "tracking-keplerian": "#000000"}
    for i, sc in enumerate(scen):
        for j, b in enumerate(("unlimited", "2")):
            ax = axes[i, j]
            for c in CONFIGS:
                parts = c.split("/")
                if parts[1] != b or (len(parts) > 2 and b == "unlimited"):
                    continue
                sel = (series["scenario"] == sc) & (series["config"] == c)
                if not sel.any():
                    continue
                ks = np.asarray(series["t_s"], float)[sel]
                mean = np.asarray(series["errors_mean"], float)[sel]
                sd = np.asarray(series["errors_sd"], float)[sel]
                n = np.asarray(series["n"], float)[sel]
                half = student_t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(n)
                hours = ks / 3600.0
                rr = len(parts) > 2
                label = parts[0] + (" (round-robin)" if rr else "")
                col = colours[parts[0]]
                ax.plot(hours, mean, color=col, ls="--" if rr else "-", label=label)
                ax.fill_between(hours, mean - half, mean + half, color=col, alpha=0.2, lw=0)
            if not ax.lines:  # nothing at this budget for this scenario
                ax.set_visible(False)
                continue
            ax.set_title(f"{sc}, looks per step: {b}")
            ax.set_xlabel("time [h]")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel("errors, sum over sensors")
    labels = {}  # one legend for the figure, below the panels: the lines would hide under one per panel
    for ax in axes.flat:
        for line in ax.lines:
            labels.setdefault(line.get_label(), line)
    fig.suptitle("Missed + false + misclassified cells: mean over seeds, 95 % t band")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.legend(list(labels.values()), list(labels.keys()), loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def code_version() -> str:
    """The commit the simulator's code was at when this process started (``+local`` when
    ssa/, orbits/ or sensors/ had uncommitted changes): the code every run of the process used."""
    import subprocess

    root = HERE.parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "ssa", "orbits", "sensors"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+local" if dirty else "")


def main() -> int:
    from ssa.core.seeds import run_seeds
    from ssa.study import Table

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=12, help="master seed of the runs' random seeds")
    ap.add_argument("--workers", type=int, default=1, help="1: serial in this process; more: a process pool")
    ap.add_argument("--only", nargs="*", choices=list(SCENARIOS), help="run only these scenarios (keep the others)")
    ap.add_argument("--configs", nargs="*", choices=list(CONFIGS), help="run only these configurations")
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--from-csv", action="store_true", help="rebuild table.md and the figure from the saved csv files")
    args = ap.parse_args()
    out = Path(args.out)
    runs_csv, series_csv, objects_csv = out / "runs.csv", out / "series.csv", out / "objects.csv"
    if not args.from_csv:
        seeds = run_seeds(args.seed, args.runs)
        for mod in ("ssa.sim.build", "ssa.sim.loop", "ssa.sim.tracking", "ssa.core.transition"):
            importlib.import_module(mod)  # load the simulator now: every run of this process uses this code
        code = code_version()
        todo = [s for s in SCENARIOS if not args.only or s in args.only]
        for sc in todo:  # one batch per (scenario, configuration), saved as soon as it is done
            for c in SCENARIO_CONFIGS.get(sc, CONFIGS):
                if args.configs and c not in args.configs:
                    continue
                items = [(sc, c, seed) for seed in seeds]
                results = measure_many(items, args.workers, progress=True)
                rows, srows, orows = [], [], []
                for r, (item, v) in enumerate(zip(items, results)):
                    key = {"scenario": sc, "config": c, "run": r, "seed": item[2], "code": code}
                    rows.append({**key, **{k: v[k] for k in MEASURES}})
                    for x in v["series"]:
                        srows.append({"scenario": sc, "config": c, "run": r, "t_s": x[0] * v["step_s"],
                                      "missed": x[1], "false": x[2], "misclassified": x[3]})
                    for o in v["objects"]:
                        orows.append({**key, "object": o[0], "a_km": o[1], "e": o[2], "first_track_s": o[3],
                                      "custody": o[4]})
                srows = series_summary(srows)
                for path, new in zip((runs_csv, series_csv, objects_csv), (rows, srows, orows)):
                    old = []
                    if path.exists():  # keep every other (scenario, configuration) already saved
                        t = Table.read_csv(path)
                        keep = ~((np.asarray(t["scenario"]) == sc) & (np.asarray(t["config"]) == c))
                        old = t.select(keep).rows()
                    if old or new:
                        Table.from_rows([*old, *new]).write(path, overwrite=True)
                print(f"{sc} {c}: done", file=sys.stderr)
    runs = Table.read_csv(runs_csv)
    text = tables(runs)
    (out / "table.md").write_text(text)
    figure(Table.read_csv(series_csv), out / "errors_over_time.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
