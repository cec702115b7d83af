"""Where a study's tasks run: in this process, a local process pool, or a Dask cluster.

:func:`run_tasks` maps a module-level function over picklable items on an
:class:`Engine` and returns one :class:`TaskOutcome` per item **in item order**,
whatever the engine, the number of workers and the order of completion. A task that
raises is reported (``ok=False``, the error text and traceback) and the others go on.

- ``Engine.serial()``: a loop in this process (debugging, tiny studies).
- ``Engine.process(K)``: ``concurrent.futures.ProcessPoolExecutor`` with K workers and
  the ``forkserver`` start method (``spawn`` if unavailable). Not ``fork``: a forked
  child of a process whose numba threading layer or other threads are running can hang.
  The fork server preloads ``ssa.study._forkserver`` so each worker starts with the
  simulator imported (no IERS table is read: the Earth angle needs none; see
  docs/montecarlo.md for the measured start-up times).
- ``Engine.dask(address)``: an existing ``distributed`` scheduler; ``Engine.dask_local(N)``
  a ``LocalCluster(n_workers=N, processes=True, threads_per_worker=1)`` on 127.0.0.1
  with the dashboard off, closed afterwards. Needs the ``distributed`` package.

Every worker runs one task at a time with numba limited to one thread (parallelism
comes from the workers), and first calls the ``warm`` function once (e.g. a two-step
run that loads the numba caches), so the first task does not pay for it.

Interruption: a KeyboardInterrupt in the caller (Ctrl-C) stops the study: pending tasks
are cancelled, pool workers are stopped (they ignore SIGINT themselves, so a Ctrl-C sent
to the whole process group does not kill a task half-way), and :class:`TasksInterrupted`
(a KeyboardInterrupt) carries the outcomes of the tasks that had finished, the others
marked ``not_run``. On a Dask engine the finished outcomes are not kept.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from typing import Callable, Iterable

from ssa.errors import InputError
from ssa.study.tasks import TaskOutcome, init_worker, run_guarded


@dataclass(frozen=True)
class Engine:
    """How to run tasks: ``kind`` "serial", "process" or "dask"."""

    kind: str
    workers: int | None = None  # process: pool size (None: all cores); dask-local: n_workers
    address: str | None = None  # dask: scheduler address; None with kind "dask": a LocalCluster
    connect_timeout_s: float = 30.0  # dask scheduler: how long to wait for the connection and a first worker
    start_method: str = "forkserver"  # process pools only

    @classmethod
    def serial(cls) -> Engine:
        return cls("serial")

    @classmethod
    def process(cls, workers: int | None = None, start_method: str = "forkserver") -> Engine:
        _check_workers("workers", workers)
        if start_method not in ("forkserver", "spawn", "fork"):
            raise ValueError(f"start_method must be 'forkserver', 'spawn' or 'fork'; got {start_method!r}")
        return cls("process", workers=workers, start_method=start_method)

    @classmethod
    def dask(cls, address: str, connect_timeout_s: float = 30.0) -> Engine:
        if not isinstance(address, str) or not address.strip():
            raise InputError(f"address: expected a scheduler address such as tcp://10.0.0.5:8786; got {address!r}")
        if not (isinstance(connect_timeout_s, (int, float)) and 0 < connect_timeout_s < 1e6):
            raise InputError(f"connect_timeout_s: expected seconds > 0; got {connect_timeout_s!r}")
        return cls("dask", address=address.strip(), connect_timeout_s=float(connect_timeout_s))

    @classmethod
    def dask_local(cls, workers: int) -> Engine:
        _check_workers("workers", workers)
        if workers is None:
            raise InputError("workers: expected a number of workers >= 1")
        return cls("dask", workers=workers)

    def describe(self, n_tasks: int | None = None) -> str:
        if self.kind == "serial":
            return "serial (this process)"
        if self.kind == "process":
            k = self.pool_size(n_tasks)
            return f"process pool, {k} worker{'s' if k != 1 else ''} ({self.start_method})"
        if self.address:
            return f"dask scheduler {self.address}"
        return f"dask LocalCluster, {self.workers} worker{'s' if self.workers != 1 else ''} on 127.0.0.1"

    def pool_size(self, n_tasks: int | None = None) -> int:
        k = self.workers if self.workers is not None else available_cores()
        return max(1, min(k, n_tasks)) if n_tasks else k


def available_cores() -> int:
    """Cores this process may use (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _check_workers(flag: str, n) -> None:
    if n is None:
        return
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"{flag} must be a positive integer; got {n!r}")


class TasksInterrupted(KeyboardInterrupt):
    """:func:`run_tasks` was interrupted; ``outcomes`` holds one outcome per item in item
    order (finished tasks as they ended, the rest with ``not_run=True``), ``report`` the timing."""

    def __init__(self, outcomes: list[TaskOutcome], report: EngineReport):
        super().__init__(f"interrupted after {sum(not o.not_run for o in outcomes)} of {len(outcomes)} tasks")
        self.outcomes = outcomes
        self.report = report


@dataclass
class EngineReport:
    """Wall-clock facts of a :func:`run_tasks` call, for overhead figures [s]."""

    engine: str
    workers: int  # worker processes used (1 for serial)
    wall_s: float  # from the call until the last outcome arrived (start-up and shut-down included)
    first_start_s: float  # from the call until the first task began in a worker (start-up, warm-up)
    span_s: float  # from the first task's start to the last task's end (worker clocks)
    busy_s: float  # sum of the task durations in the workers

    @property
    def overhead(self) -> float:
        """Steady-state overhead: (workers x span - busy) / busy (0 = workers never idle
        between tasks and nothing but the tasks ran)."""
        return (self.workers * self.span_s - self.busy_s) / self.busy_s if self.busy_s > 0 else float("nan")


def _not_run(index: int) -> TaskOutcome:
    return TaskOutcome(index, False, None, "not run: the study was interrupted", not_run=True)


def _progress_bar(total: int, progress: bool, desc: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc=desc, dynamic_ncols=True, file=sys.stderr)


def run_tasks(fn: Callable, items: Iterable, engine: Engine | None = None, *,
              warm: tuple[Callable, tuple] | None = None, progress: bool = False,
              desc: str = "runs") -> tuple[list[TaskOutcome], EngineReport]:
    """Run ``fn(item)`` for every item on ``engine`` (default: a process pool on all cores).

    ``fn`` and ``warm = (function, args)`` must be importable module-level functions and
    items picklable (process and dask engines). Returns the outcomes in item order and an
    :class:`EngineReport`. ``progress``: a tqdm bar on stderr as tasks complete.
    """
    if engine is not None and not isinstance(engine, Engine):
        raise InputError(f"engine: {engine!r}; expected an Engine: Engine.serial(), Engine.process(workers), "
                         "Engine.dask_local(workers) or Engine.dask(address)")
    items = list(items)
    engine = engine or Engine.process()
    t0 = time.perf_counter()
    t_call = time.time()
    if not items:
        return [], EngineReport(engine.describe(0), 0, 0.0, 0.0, 0.0, 0.0)
    bar = _progress_bar(len(items), progress, desc)
    outcomes: list[TaskOutcome] = []  # filled as tasks finish, so an interruption keeps them
    n_workers = 1 if engine.kind == "serial" else engine.pool_size(len(items))
    try:
        if engine.kind == "serial":
            init_worker(warm, one_thread=False)  # the caller's numba settings stay as they are
            for i, item in enumerate(items):
                outcomes.append(run_guarded(fn, i, item))
                if bar is not None:
                    bar.update(1)
        elif engine.kind == "process":
            from ssa.study.pool import run_pool

            run_pool(fn, items, engine, warm, bar, outcomes)
        elif engine.kind == "dask":
            from ssa.study._dask import run_dask

            done, n_workers = run_dask(fn, items, engine, warm, bar)
            outcomes.extend(done)
        else:
            raise ValueError(f"engine.kind must be 'serial', 'process' or 'dask'; got {engine.kind!r}")
    except KeyboardInterrupt:
        finished = {o.index for o in outcomes}
        outcomes.extend(_not_run(i) for i in range(len(items)) if i not in finished)
        raise TasksInterrupted(*_report(outcomes, engine, n_workers, t0, t_call)) from None
    finally:
        if bar is not None:
            bar.close()
    return _report(outcomes, engine, n_workers, t0, t_call)


def _report(outcomes: list[TaskOutcome], engine: Engine, n_workers: int, t0: float,
            t_call: float) -> tuple[list[TaskOutcome], EngineReport]:
    """The outcomes sorted into item order, and the :class:`EngineReport` of the call."""
    outcomes.sort(key=lambda o: o.index)
    wall = time.perf_counter() - t0
    ran = [o for o in outcomes if o.t_start == o.t_start]  # tasks that reached a worker
    first = min((o.t_start for o in ran), default=float("nan"))
    last = max((o.t_end for o in ran), default=float("nan"))
    busy = sum(o.duration_s for o in ran)
    return outcomes, EngineReport(engine.describe(len(outcomes)), n_workers, wall, first - t_call, last - first, busy)


