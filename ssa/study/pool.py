"""The local process-pool engine of :func:`ssa.study.engine.run_tasks`.

Workers start through the ``forkserver`` (``spawn`` where it is missing), which preloads
``ssa.study._forkserver``. A worker that dies (killed, out of memory) fails only the
task it was running; the others go again on a fresh pool (:func:`run_pool`).
"""

from __future__ import annotations

import os
from typing import Callable

from ssa.study.tasks import TaskOutcome, failed_outcome, init_worker, run_guarded

__all__ = ["MAX_WORKER_DEATHS", "PRELOAD", "run_marked", "run_pool", "stop_pool"]

#: modules the fork server imports once, so workers start with them loaded
PRELOAD = ["ssa.study._forkserver"]


def _context(method: str):
    import multiprocessing as mp

    if method == "forkserver" and "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn" if method == "forkserver" else method)


def stop_pool(ex) -> None:
    """Cancel what has not started and stop the workers now (not after their current task)."""
    ex.shutdown(wait=False, cancel_futures=True)
    terminate = getattr(ex, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


#: times a task may be running in a worker that dies (killed, out of memory) before it is failed
MAX_WORKER_DEATHS = 2


def run_marked(fn: Callable, index: int, item, marks: str) -> TaskOutcome:
    """:func:`run_guarded` with a file ``marks/<index>`` present while the task runs, so the
    parent can tell which tasks were running in a worker that died."""
    mark = os.path.join(marks, str(index))
    open(mark, "w").close()
    try:
        return run_guarded(fn, index, item)
    finally:
        os.unlink(mark)


def run_pool(fn, items, engine, warm, bar, outcomes: list[TaskOutcome]) -> None:
    """Run the items on a process pool, appending each outcome to ``outcomes`` as it arrives.

    A worker that dies breaks the pool, and the pool stops its other workers with it.
    The tasks that were running then (told by their marks) are suspects, charged one
    death each; each suspect goes again alone on a fresh one-worker pool, where a death
    is its own; a task charged :data:`MAX_WORKER_DEATHS` times is failed with a message
    saying so. The other unfinished tasks go again on a fresh pool, uncharged, unless the
    workers died before any task started, twice in a row (e.g. a script without the
    ``__main__`` guard): then every task left is failed, saying why.
    """
    import tempfile

    deaths: dict[int, int] = {}
    todo = list(range(len(items)))
    stillborn = 0  # pools in a row whose workers all died before any task started
    with tempfile.TemporaryDirectory(prefix="ssa-study-") as marks:
        while todo:
            broken, running = _pool_round(fn, items, todo, engine, warm, bar, outcomes, marks)
            stillborn = stillborn + 1 if (len(broken) == len(todo) and not running) else 0
            if stillborn >= MAX_WORKER_DEATHS:  # not a task's fault: no worker can start (see the message)
                for i in broken:
                    _failed(i, f"the worker processes died as they started, before any task ran ({stillborn} pools "
                               "in a row): a script that calls run_study at its top level must call it under "
                               "`if __name__ == \"__main__\":`, since each worker starts by importing the main "
                               "module (docs/montecarlo.md); else the workers cannot start here (memory, process "
                               "limits)", outcomes, bar)
                return
            suspects = [i for i in broken if i in running]
            todo = [i for i in broken if i not in running]
            for i in suspects:
                deaths[i] = 1
                while deaths[i] < MAX_WORKER_DEATHS:
                    if not _pool_round(fn, items, [i], engine, warm, bar, outcomes, marks)[0]:
                        break  # ran to its end this time
                    deaths[i] += 1
                else:
                    _failed(i, f"the worker running this task died {deaths[i]} times (killed, or out of memory)",
                            outcomes, bar)


def _failed(i: int, why: str, outcomes: list[TaskOutcome], bar) -> None:
    from concurrent.futures.process import BrokenProcessPool

    outcomes.append(failed_outcome(i, BrokenProcessPool(why)))
    if bar is not None:
        bar.update(1)


def _pool_round(fn, items, todo: list[int], engine, warm, bar, outcomes: list[TaskOutcome],
                marks: str) -> tuple[list[int], set[int]]:
    """One pool's life: run ``todo``; returns the tasks a broken pool left unfinished and
    those of them that were running when it broke (their marks, which are then cleared)."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    k = engine.pool_size(len(todo))
    ex = ProcessPoolExecutor(max_workers=k, mp_context=_context(engine.start_method), initializer=init_worker,
                             initargs=(warm, True, True))
    pending: dict = {}
    broken: list[int] = []
    try:
        pending.update({ex.submit(run_marked, fn, i, items[i], marks): i for i in todo})
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                try:
                    outcomes.append(fut.result())
                except BrokenProcessPool:  # a worker died: try again on a fresh pool
                    broken.append(i)
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. the item could not be pickled
                    outcomes.append(failed_outcome(i, exc))
                if bar is not None:
                    bar.update(1)
    except BaseException:
        for fut in pending:  # finished while we were told to stop: keep them
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                outcomes.append(fut.result())
        stop_pool(ex)
        raise
    ex.shutdown(wait=True)
    running = {int(name) for name in os.listdir(marks)}
    for name in os.listdir(marks):
        os.unlink(os.path.join(marks, name))
    return sorted(broken), running
