"""Monte Carlo studies of a scenario: R runs per sweep point, on any engine.

>>> from ssa.study import run_study, Engine
>>> res = run_study("sbss-paper", runs=20, sweeps=["decision.gamma=0.01,0.05"],
...                 engine=Engine.process(2))                     # doctest: +SKIP
>>> res.table            # one row per run
>>> res.aggregate()      # one row per sweep point: mean, std, 95 % interval per metric

Seeds: run r of every sweep point gets the same seed ``run_seeds(master_seed, R)[r]``
(common random numbers: differences between sweep points are not blurred by different
random draws); ``common_seeds=False`` gives every (point, run) its own seed instead,
``run_seeds(master_seed, P * R)[p * R + r]``. The seed is written into the run's scenario
(``simulation.seed``), so random populations are redrawn per run by the scenario's own
mechanism (``ssa.core.seeds``) and the observation streams follow.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ssa.errors import InputError
from ssa.io.files import OVERWRITE_HINT
from ssa.study.engine import Engine, EngineReport, TaskOutcome, TasksInterrupted, run_tasks
from ssa.study.runs import SERIES_COLUMNS, RunTask, execute_run, metric_columns, warm_up
from ssa.core.seeds import run_seeds
from ssa.study.sweep import Sweep, apply_point, parse_sweep, sweep_points
from ssa.study.table import FAILED, LEVEL, NOT_RUN, OK, Table, aggregate


class StudyWarning(UserWarning):
    """Some runs of a study failed (the study finished the others)."""


class StudyInterrupted(KeyboardInterrupt):
    """A study was interrupted (Ctrl-C, or SIGTERM turned into one); ``result`` holds every
    row: the finished runs as they ended, the others with status "not run"."""

    def __init__(self, result: StudyResult):
        super().__init__(f"interrupted after {result.n_finished} of {len(result.table)} runs")
        self.result = result


#: per-run counts of events, often 0 (their intervals never go below 0; see :func:`metric_kind`).
#: Steps, observations and decisions are counts too, but fixed or far from 0: "continuous".
COUNT_METRICS = frozenset({"missed", "false", "misclassified", "errors"})
#: per-run numbers of objects (bounded by the objects there are, often the same in every run):
#: not Poisson counts (a Poisson interval of a 3 in every run reached past 4 objects); "nonnegative"
OBJECT_COUNT_METRICS = frozenset({"objects_viewed", "objects_correct", "objects_final_correct", "geo_final_correct",
                                  "objects_tracked"})
#: per-run shares of time in [0, 1] (custody of the objects after their first track)
FRACTION_METRICS = frozenset({"custody_mean", "custody_min", "custody_off_geo_mean", "custody_off_geo_min"})
#: per-sensor (``s<id>_<m>``) counts of events, and per-object (``o<id>_<m>``) 0/1 outcomes
SENSOR_COUNT_METRICS = frozenset({"missed", "false", "misclassified"})
OBJECT_PROPORTION_METRICS = frozenset({"final_correct", "final_wrong"})


def metric_kind(name: str) -> str:
    """"count", "proportion" (a 0/1 outcome per run), "fraction" (a share in [0, 1] per
    run), "nonnegative" (a number of objects per run) or "continuous": what the per-run metric ``name`` is, for the interval of its
    mean (:func:`ssa.study.table.interval`)."""
    if name in COUNT_METRICS:
        return "count"
    if name in FRACTION_METRICS:
        return "fraction"
    if name in OBJECT_COUNT_METRICS:
        return "nonnegative"
    if name == "geo_all_final_correct":
        return "proportion"
    prefix, _, rest = name.partition("_")
    if prefix[:1] == "s" and prefix[1:].isdigit() and rest in SENSOR_COUNT_METRICS:
        return "count"
    if prefix[:1] == "o" and prefix[1:].isdigit() and rest in OBJECT_PROPORTION_METRICS:
        return "proportion"
    return "continuous"


#: key columns of a per-run table, before the sweep columns
KEY_COLUMNS = ("point", "run", "seed")
#: status columns, after the sweep columns
STATUS_COLUMNS = ("status", "error")


@dataclass
class StudyPlan:
    """Everything decided before the first run: points, their scenarios, seeds, tasks."""

    scenario_name: str
    runs: int
    master_seed: int
    sweeps: list[Sweep]
    points: list[dict]  # sweep values per point
    texts: list[str]  # TOML of each point's scenario
    seeds: np.ndarray  # (P, R) int
    columns: list[str]  # metric columns, union over points in order
    tasks: list[RunTask]

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def sweep_paths(self) -> list[str]:
        return [s.path for s in self.sweeps]


def _record_name(name: str, point: int, run: int, seed: int) -> str:
    return f"{name}_p{point:03d}_r{run:04d}_seed{seed}.mcap"


#: runs in one study at most (sweep points x runs): beyond it the tasks alone would not fit
MAX_RUNS = 1_000_000


def plan_study(scenario, runs: int, sweeps: Sequence[Sweep | str] = (), *, master_seed: int | None = None,
               common_seeds: bool = True, record_dir: str | os.PathLike | None = None, overwrite: bool = False,
               series_points: int = 0) -> StudyPlan:
    """Check everything and build the tasks; raises :class:`InputError` naming the field.

    ``scenario``: a :class:`~ssa.scenario.Scenario`, a file path or a built-in name.
    ``sweeps``: :class:`Sweep` objects or ``"PATH=V1,V2"`` strings (cartesian product,
    first varying slowest). ``master_seed``: default the scenario's ``simulation.seed``.
    ``record_dir``: write each run's MCAP recording there (an existing one is refused
    unless ``overwrite``). ``series_points``: keep J(t)
    at that many steps per run for :attr:`StudyResult.series`.
    """
    from ssa.scenario.loading import as_scenario

    scenario = as_scenario(scenario)
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InputError(f"runs must be a positive integer; got {runs!r}")
    runs = int(runs)
    if master_seed is None:
        master_seed = scenario.simulation.seed
    if isinstance(master_seed, bool) or not isinstance(master_seed, (int, np.integer)) or master_seed < 0:
        raise InputError(f"master_seed must be an integer >= 0; got {master_seed!r}")
    if isinstance(series_points, bool) or not isinstance(series_points, (int, np.integer)) or series_points < 0:
        raise InputError(f"series_points must be an integer >= 0; got {series_points!r}")
    parsed = [s if isinstance(s, Sweep) else parse_sweep(s, scenario) for s in sweeps]
    from ssa.scenario.overrides import parse_path

    for sw in parsed:
        if parse_path(sw.path) == ["simulation", "seed"]:
            raise InputError(f"sweep {sw.path}: each run's seed comes from the master seed (master_seed, --seed), "
                             "so a swept simulation.seed would change nothing; give more runs instead")
    n_points = int(np.prod([len(s.values) for s in parsed], dtype=np.float64)) if parsed else 1
    if runs * n_points > MAX_RUNS:
        raise InputError(f"runs: {runs} x {n_points} sweep point(s) = {runs * n_points:.3g} runs; at most "
                         f"{MAX_RUNS:,} in one study (every run keeps a task and a row in memory, about "
                         f"{runs * n_points * 4e-6:.3g} GB for these, at ~4 kB a run)")
    points = sweep_points(parsed)
    scen_points = [apply_point(scenario, p) for p in points]
    texts = [s.to_toml() for s in scen_points]
    P = len(points)
    if common_seeds:
        seeds = np.tile(np.array(run_seeds(int(master_seed), runs), dtype=np.int64), (P, 1))
    else:
        seeds = np.array(run_seeds(int(master_seed), P * runs), dtype=np.int64).reshape(P, runs)
    columns: dict[str, None] = {}
    for s in scen_points:
        for c in metric_columns(s):
            columns.setdefault(c, None)
    if record_dir is not None:
        record_dir = Path(record_dir)
        if not record_dir.exists():
            raise InputError(f"record_dir: {str(record_dir)!r} does not exist; expected an existing directory "
                             "(create it first)")
        if not record_dir.is_dir():
            raise InputError(f"record_dir: {str(record_dir)!r} is not a directory")
        if not os.access(record_dir, os.W_OK):
            raise InputError(f"record_dir: {str(record_dir)!r} is not writable")
    tasks = []
    for p in range(P):
        for r in range(runs):
            seed = int(seeds[p, r])
            rec = None if record_dir is None else record_dir / _record_name(scenario.name, p, r, seed)
            if rec is not None and not overwrite and (rec.exists() or rec.is_symlink()):
                raise InputError(f"record_dir: {str(rec)!r} exists; {OVERWRITE_HINT}")
            rec = None if rec is None else str(rec)
            tasks.append(RunTask(p, r, seed, texts[p], rec, int(series_points)))
    return StudyPlan(scenario.name, runs, int(master_seed), parsed, points, texts, seeds, list(columns), tasks)


@dataclass
class StudyResult:
    """Per-run table, optional J(t) table, failures, and the engine's timing report."""

    plan: StudyPlan
    table: Table  # one row per run, sorted by (point, run)
    series: Table | None  # long format: run key, sweep values, SERIES_COLUMNS; None if not kept
    outcomes: list[TaskOutcome] = field(repr=False, default_factory=list)
    report: EngineReport | None = None
    timings: Table | None = None  # per run: worker, build_s, simulate_s, task_s (not part of `table`)

    @property
    def failed(self) -> Table:
        """Rows of the runs that raised (status "failed"), with seed, sweep values, error."""
        return self.table.select(self.table["status"] == FAILED)

    @property
    def n_failed(self) -> int:
        return int((self.table["status"] == FAILED).sum())

    @property
    def n_finished(self) -> int:
        """Runs that ended, well or not (all of them unless the study was interrupted)."""
        return int((self.table["status"] != NOT_RUN).sum())

    def aggregate(self, metrics: Sequence[str] | None = None, *, level: float = LEVEL, method: str = "t",
                  resamples: int = 2000, seed: int = 0) -> Table:
        """Per sweep point: mean, std and interval of every metric (see :func:`ssa.study.table.aggregate`;
        counts and 0/1 outcomes get their own intervals, :func:`metric_kind`)."""
        by = ["point", *self.plan.sweep_paths]
        return aggregate(self.table, by, metrics if metrics is not None else self.plan.columns, level=level,
                         method=method, resamples=resamples, seed=seed, kinds=metric_kind)

    def overhead(self) -> dict:
        """Timing figures [s]: the study's wall time against the in-worker simulate times.

        ``per_run_overhead_s`` = (workers x wall - sum of simulate times) / runs, and its
        ratio to the mean simulate time; ``steady_*`` the same with the engine's span
        (first task start to last task end, so pool start-up and shut-down are left out).
        """
        t = self.timings
        rep = self.report
        if t is None or rep is None or not len(t):
            return {}
        sim = float(np.nansum(t["simulate_s"]))
        n = len(t)
        mean_sim = sim / n
        out = {"runs": n, "workers": rep.workers, "wall_s": rep.wall_s, "first_start_s": rep.first_start_s,
               "span_s": rep.span_s, "simulate_sum_s": sim, "simulate_mean_s": mean_sim,
               "task_sum_s": rep.busy_s}
        out["per_run_overhead_s"] = (rep.workers * rep.wall_s - sim) / n
        out["per_run_overhead_ratio"] = out["per_run_overhead_s"] / mean_sim if mean_sim > 0 else math.nan
        out["steady_per_run_overhead_s"] = (rep.workers * rep.span_s - sim) / n
        out["steady_per_run_overhead_ratio"] = out["steady_per_run_overhead_s"] / mean_sim if mean_sim > 0 else math.nan
        return out


def _assemble(plan: StudyPlan, outcomes: list[TaskOutcome]) -> tuple[Table, Table | None, Table]:
    paths = plan.sweep_paths
    rows, series_rows, timing_rows = [], [], []
    series_parts: list[np.ndarray] = []
    for task, o in zip(plan.tasks, outcomes):
        key = {"point": task.point, "run": task.run, "seed": task.seed}
        sweep = {p: plan.points[task.point][p] for p in paths}
        row = {**key, **sweep, "status": OK if o.ok else (NOT_RUN if o.not_run else FAILED), "error": o.error}
        value = o.value
        if o.ok:
            row.update(value.row)
            if value.series is not None and len(value.series):
                series_parts.append(value.series)
                series_rows.append((key, sweep, len(value.series)))
        timing_rows.append({**key, "worker": o.worker, "build_s": value.build_s if o.ok else None,
                            "simulate_s": value.simulate_s if o.ok else None,
                            "task_s": o.duration_s if o.t_start == o.t_start else None})
        rows.append(row)
    columns = [*KEY_COLUMNS, *paths, *STATUS_COLUMNS, *plan.columns]
    table = Table.from_rows(rows, columns)
    series = None
    if plan.tasks and plan.tasks[0].series_points:
        cols: dict[str, list] = {c: [] for c in (*KEY_COLUMNS, *paths)}
        for key, sweep, n in series_rows:
            for c, v in {**key, **sweep}.items():
                cols[c].extend([v] * n)
        data = np.concatenate(series_parts) if series_parts else np.empty((0, len(SERIES_COLUMNS)))
        values = {c: data[:, j] for j, c in enumerate(SERIES_COLUMNS)}
        values["step"] = values["step"].astype(np.int64)
        series = Table({**cols, **values})
    timings = Table.from_rows(timing_rows, [*KEY_COLUMNS, "worker", "build_s", "simulate_s", "task_s"])
    return table, series, timings


def _remove_partials(plan: StudyPlan, outcomes: list[TaskOutcome]) -> None:
    """Remove the partial recordings of runs stopped half-way (their workers were stopped)."""
    from ssa.io.files import partial_path

    for task, o in zip(plan.tasks, outcomes):
        if o.not_run and task.record_path is not None:
            pattern = partial_path(task.record_path, 0).name.replace(".0.partial", ".*.partial")
            for path in Path(task.record_path).parent.glob(pattern):
                path.unlink(missing_ok=True)


def run_plan(plan: StudyPlan, engine: Engine | None = None, *, progress: bool = False) -> StudyResult:
    """Execute a :class:`StudyPlan`; the study finishes even when some runs fail.

    Interrupted (KeyboardInterrupt): raises :class:`StudyInterrupted` with the result of
    the runs that finished (the others' rows have status "not run").
    """
    warm = (warm_up, (plan.texts[0],)) if plan.texts else None
    try:
        outcomes, report = run_tasks(execute_run, plan.tasks, engine, warm=warm, progress=progress,
                                     desc=plan.scenario_name)
    except TasksInterrupted as exc:
        _remove_partials(plan, exc.outcomes)
        table, series, timings = _assemble(plan, exc.outcomes)
        raise StudyInterrupted(StudyResult(plan, table, series, exc.outcomes, exc.report, timings)) from None
    table, series, timings = _assemble(plan, outcomes)
    return StudyResult(plan, table, series, outcomes, report, timings)


def run_study(scenario, runs: int, sweeps: Sequence[Sweep | str] = (), *, engine: Engine | None = None,
              master_seed: int | None = None, common_seeds: bool = True,
              record_dir: str | os.PathLike | None = None, series_points: int = 0,
              progress: bool = False) -> StudyResult:
    """Plan (:func:`plan_study`) and run (:func:`run_plan`) a Monte Carlo study.

    ``engine``: default a process pool on all cores. Failed runs are rows with
    ``status == "failed"`` and the error text; a warning names their seeds.
    """
    plan = plan_study(scenario, runs, sweeps, master_seed=master_seed, common_seeds=common_seeds,
                      record_dir=record_dir, series_points=series_points)
    res = run_plan(plan, engine, progress=progress)
    if res.n_failed:
        f = res.failed
        shown = "; ".join(f"point {p} run {r} seed {s}: {e}" for p, r, s, e in
                          zip(f["point"][:5], f["run"][:5], f["seed"][:5], f["error"][:5]))
        warnings.warn(f"{res.n_failed} of {len(res.table)} runs failed ({shown}"
                      + ("; ..." if res.n_failed > 5 else "") + ")", StudyWarning, stacklevel=2)
    return res
