"""The Dask ``distributed`` engine of :func:`ssa.study.engine.run_tasks` (imported only when used)."""

from __future__ import annotations

import logging

from distributed import Client, LocalCluster, WorkerPlugin, as_completed

from ssa.errors import InputError
from ssa.study.tasks import failed_outcome, init_worker, new_key, run_guarded

class WarmPlugin(WorkerPlugin):
    """Runs :func:`ssa.study.engine.init_worker` on every worker, present and future."""

    def __init__(self, warm):
        self.warm = warm

    def setup(self, worker) -> None:  # noqa: ARG002 - the WorkerPlugin protocol
        init_worker(self.warm)


def _client(engine):
    if engine.address:
        try:
            client = Client(engine.address, timeout=f"{engine.connect_timeout_s}s")
        except (OSError, TimeoutError, ValueError, MemoryError) as exc:  # MemoryError: a non-Dask server's bytes
            raise InputError(f"scheduler {engine.address}: cannot connect to a Dask scheduler there "
                             f"({type(exc).__name__}: {str(exc)[:200]})") from None
        return client, None
    cluster = LocalCluster(n_workers=engine.workers, processes=True, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address=None, silence_logs=logging.ERROR)
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def run_dask(fn, items, engine, warm, bar):
    """Submit every item, gather as they complete; returns (outcomes, number of workers)."""
    client, cluster = _client(engine)
    prefix = new_key("ssa-study")
    try:
        try:
            client.wait_for_workers(engine.workers if cluster is not None else 1, timeout=engine.connect_timeout_s)
        except TimeoutError:
            raise InputError(f"scheduler {engine.address}: no worker joined within {engine.connect_timeout_s:g} s") from None
        if warm is not None:
            client.register_plugin(WarmPlugin(warm), name=f"{prefix}-warm")
        n_workers = len(client.scheduler_info()["workers"])
        futures = [client.submit(run_guarded, fn, i, item, key=f"{prefix}-{i}", pure=False)
                   for i, item in enumerate(items)]
        index = {f.key: i for i, f in enumerate(futures)}
        outcomes = []
        for fut in as_completed(futures):
            try:
                outcomes.append(fut.result())
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the task's worker kept dying
                outcomes.append(failed_outcome(index[fut.key], exc))
            fut.release()
            if bar is not None:
                bar.update(1)
        del futures
        if warm is not None and engine.address:
            try:
                client.unregister_worker_plugin(f"{prefix}-warm")
            except Exception:  # noqa: BLE001 - a shared cluster keeps a harmless plugin at worst
                pass
        return outcomes, n_workers
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
