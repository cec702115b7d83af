"""One run of a study, as executed in a worker: scenario text + seed -> one row of metrics.

:func:`execute_run` is a pure function of its :class:`RunTask` (the scenario's TOML text
and the run's seed), so a study gives the same table on any engine, with any number of
workers, in any order of completion. Tasks carry text, not objects: a few kB each.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

#: fractions of the run at which J (mean over sensors) is kept in the per-run row
J_FRACTIONS = (0.25, 0.5, 0.75)

#: per-run metrics common to every scenario, in table order (see docs/montecarlo.md)
BASE_METRICS = (
    "steps",
    "missed", "false", "misclassified", "errors",
    "observations", "observations_shared", "decided",
    "J_mean", "J_max", *(f"J_mean_at{int(round(100 * f))}" for f in J_FRACTIONS),
    "shared_cells_max",
    "objects", "objects_viewed", "objects_correct", "objects_final_correct",
    "first_view_mean_s", "first_correct_mean_s", "all_correct_s",
    "geo_objects", "geo_final_correct", "geo_all_final_correct",
)
#: per-run metrics of a scenario with tracking on (``tracking.enabled``), after the base ones
TRACKING_METRICS = ("search_looks", "track_looks", "objects_tracked", "custody_mean", "custody_min",
                    "custody_off_geo_mean", "custody_off_geo_min", "error_median_km")
SENSOR_METRICS = ("missed", "false", "misclassified", "observations", "decided", "J")
OBJECT_METRICS = ("first_view_s", "first_correct_s", "final_correct", "final_wrong")
#: columns of the long-format J(t) table, after the run key
SERIES_COLUMNS = ("step", "t_s", "J_mean", "J_max", "observations", "errors")


def metric_columns(scenario) -> list[str]:
    """Metric column names of a run of ``scenario``, in table order.

    Base metrics, then per sensor ``s<id>_<metric>`` and per explicit ``[[objects]]``
    entry ``o<id>_<metric>`` (population objects are redrawn per run: only counted in
    the ``objects_*`` aggregates).
    """
    cols = list(BASE_METRICS)
    if scenario.tracking_config.enabled:
        cols += TRACKING_METRICS
    for s in scenario.sensors:
        cols += [f"s{s.id}_{m}" for m in SENSOR_METRICS]
    for o in scenario.objects:
        cols += [f"o{o.id}_{m}" for m in OBJECT_METRICS]
    return cols


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run: a few kB of text and numbers."""

    point: int  # sweep point index
    run: int  # run index within the point
    seed: int  # simulation.seed of this run
    scenario_text: str  # TOML of the sweep point's scenario (seed replaced in the worker)
    record_path: str | None = None  # write an MCAP recording here (None: no recording)
    series_points: int = 0  # samples of J(t) kept for the long-format table (0: none)


@dataclass
class RunOutput:
    """A finished run: its metric row, optional J(t) samples and in-worker timings."""

    row: dict  # metric name -> float
    series: np.ndarray | None  # (n, len(SERIES_COLUMNS)) float, or None
    build_s: float  # scenario parse + build_world [s]
    simulate_s: float  # simulate() wall time [s]


@functools.lru_cache(maxsize=16)
def _parse(text: str):
    from ssa.scenario import parse_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # shown once when the study was planned
        return parse_scenario(text, source="<study>")


def run_scenario(text: str, seed: int):
    """The validated scenario of ``text`` with ``simulation.seed = seed``."""
    from ssa.scenario import scenario_with

    return scenario_with(_parse(text), {"simulation.seed": int(seed)})


def _final(m: dict, name: str) -> np.ndarray:
    return m[name][-1].astype(float) if len(m[name]) else np.zeros(m[name].shape[1])


def run_metrics(scenario, world, result) -> dict:
    """Metrics of one finished run (see :func:`metric_columns`), floats (NaN: not defined).

    Errors, observations, decided cells and J are at the last step; missed/false/
    misclassified are summed over sensors (each sensor's own map counts). Times are s
    from the epoch, NaN where it never happened; ``all_correct_s`` is when the last object
    was first decided correctly (NaN: some object never was). ``observations_shared``: the
    observations a sensor absorbed from linked sensors, over the run and the sensors (the
    fusion's gain). ``*_final_correct``: the object's final
    cell was observed by at least one sensor and every such sensor ends with the
    correct decision there (``ssa.sim.summary.object_statuses``); ``o<id>_final_wrong``: at
    least one of them ends with a wrong decision there (neither: an observer is undecided).
    """
    from ssa.sim.summary import object_statuses

    m = result.metrics
    T = result.n_steps
    row: dict[str, float] = {"steps": float(T)}
    missed, false, miscls = (_final(m, k) for k in ("missed", "false", "misclassified"))
    obs, decided, J = _final(m, "n_obs_total"), _final(m, "n_decided"), _final(m, "J")
    shared = (np.asarray(m["n_fused_step"], dtype=float) - np.asarray(m["n_obs_step"], dtype=float)).sum()
    row.update(missed=missed.sum(), false=false.sum(), misclassified=miscls.sum(),
               errors=missed.sum() + false.sum() + miscls.sum(), observations=obs.sum(),
               observations_shared=shared, decided=decided.sum(),
               J_mean=J.mean() if len(J) else math.nan, J_max=J.max() if len(J) else math.nan)
    for f in J_FRACTIONS:
        k = int(round(f * (T - 1))) if T else -1
        row[f"J_mean_at{int(round(100 * f))}"] = float(m["J"][k].mean()) if T else math.nan
    row["shared_cells_max"] = float(result.shared_cells.max(initial=0))

    statuses = object_statuses(world, result)
    final_ok = np.array([bool(s.final_observers) and len(s.final_correct) == len(s.final_observers)
                         for s in statuses], dtype=bool)
    final_wrong = _final_wrong(world, result, statuses)
    fv = np.array([math.nan if s.first_view_s is None else s.first_view_s for s in statuses], dtype=float)
    fc = np.array([math.nan if s.first_correct_s is None else s.first_correct_s for s in statuses], dtype=float)
    geo = np.array([s.geo for s in statuses], dtype=bool)
    row.update(objects=float(len(statuses)), objects_viewed=float(np.isfinite(fv).sum()),
               objects_correct=float(np.isfinite(fc).sum()), objects_final_correct=float(final_ok.sum()),
               first_view_mean_s=float(fv[np.isfinite(fv)].mean()) if np.isfinite(fv).any() else math.nan,
               first_correct_mean_s=float(fc[np.isfinite(fc)].mean()) if np.isfinite(fc).any() else math.nan,
               all_correct_s=float(fc.max()) if len(fc) and np.isfinite(fc).all() else math.nan,
               geo_objects=float(geo.sum()), geo_final_correct=float((final_ok & geo).sum()),
               geo_all_final_correct=float(final_ok[geo].all()) if geo.any() else math.nan)

    tracking = result.extra.get("tracking")
    if tracking is not None:
        row.update(_tracking_metrics(tracking, geo))
    for i, sid in enumerate(result.sensor_ids):
        row.update({f"s{sid}_missed": missed[i], f"s{sid}_false": false[i], f"s{sid}_misclassified": miscls[i],
                    f"s{sid}_observations": obs[i], f"s{sid}_decided": decided[i], f"s{sid}_J": J[i]})
    index = {s.id: k for k, s in enumerate(statuses)}
    for o in scenario.objects:
        k = index[o.id]
        row.update({f"o{o.id}_first_view_s": fv[k], f"o{o.id}_first_correct_s": fc[k],
                    f"o{o.id}_final_correct": float(final_ok[k]), f"o{o.id}_final_wrong": float(final_wrong[k])})
    return {k: float(v) for k, v in row.items()}


def _tracking_metrics(tracking: dict, geo: np.ndarray) -> dict:
    """Looks over the run, summed over sensors; objects with a first track; their custody (steps
    in custody / steps from the first track on) mean and minimum, over every tracked object
    and over the tracked objects off GEO (``geo`` (No,) bool, ``is_geo``: the tracking
    study's figure); the median position error of the confirmed track-steps [km]
    (``ssa.sim.tracking_totals``; NaN: not defined)."""
    from ssa.sim.tracking_totals import custody_shares

    share, tracked = custody_shares(tracking)
    custody, off_geo = share[tracked], share[tracked & ~geo]
    median = tracking["error_median_km"]
    return {"search_looks": float(np.sum(tracking["search_looks"])),
            "track_looks": float(np.sum(tracking["track_looks"])),
            "objects_tracked": float(tracked.sum()),
            "custody_mean": float(custody.mean()) if len(custody) else math.nan,
            "custody_min": float(custody.min()) if len(custody) else math.nan,
            "custody_off_geo_mean": float(off_geo.mean()) if len(off_geo) else math.nan,
            "custody_off_geo_min": float(off_geo.min()) if len(off_geo) else math.nan,
            "error_median_km": math.nan if median is None else float(median)}


def _final_wrong(world, result, statuses) -> np.ndarray:
    """(No,) bool: some sensor that observed the object's final cell ends with a *wrong*
    standing decision there (an undecided observer is neither correct nor wrong)."""
    out = np.zeros(len(statuses), dtype=bool)
    row_of = {int(sid): i for i, sid in enumerate(result.sensor_ids)}
    for k, s in enumerate(statuses):
        if s.final_cell < 0:
            continue
        rows = [row_of[sid] for sid in s.final_observers]
        out[k] = any(result.final_decided[i, s.final_cell] and result.final_decision[i, s.final_cell] != s.label
                     for i in rows)
    return out


def series_samples(result, n: int) -> np.ndarray:
    """J(t) and friends at ``n`` evenly spaced steps (first and last included): (n', 6) float.

    Columns :data:`SERIES_COLUMNS`: step, t [s], J mean and max over sensors, observations
    so far and errors (missed + false + misclassified) summed over sensors.
    """
    T = result.n_steps
    if n <= 0 or T == 0:
        return np.empty((0, len(SERIES_COLUMNS)))
    k = np.unique(np.round(np.linspace(0, T - 1, min(n, T))).astype(np.int64))
    m = result.metrics
    errors = (m["missed"] + m["false"] + m["misclassified"]).sum(axis=1)
    return np.column_stack([k, result.t_s[k], m["J"][k].mean(axis=1), m["J"][k].max(axis=1),
                            m["n_obs_total"][k].sum(axis=1), errors[k]]).astype(float)


def execute_run(task: RunTask) -> RunOutput:
    """Build and simulate one run (optionally recording it); return its metrics."""
    from ssa.sim.build import build_world
    from ssa.sim.loop import simulate

    t0 = time.perf_counter()
    scenario = run_scenario(task.scenario_text, task.seed)
    world, run_info = build_world(scenario, command_line=f"ssa-sim montecarlo (point {task.point}, run {task.run})")
    t1 = time.perf_counter()
    if task.record_path is None:
        result = simulate(world)
    else:
        from ssa.sim.run import record_world

        result = record_world(world, run_info, task.record_path,
                              summary={"point": task.point, "run": task.run, "seed": task.seed})
    row = run_metrics(scenario, world, result)
    series = series_samples(result, task.series_points) if task.series_points else None
    return RunOutput(row=row, series=series, build_s=t1 - t0, simulate_s=float(result.wall_time_s))


def warm_up(text: str) -> None:
    """Load every compiled kernel a run of ``text`` uses (numba caches), in 2 steps."""
    from ssa.sim.build import build_world
    from ssa.scenario import scenario_with
    from ssa.sim.loop import simulate

    s = _parse(text)
    s = scenario_with(s, {"simulation.duration_s": s.simulation.step_s})
    world, _ = build_world(s)
    simulate(world)
