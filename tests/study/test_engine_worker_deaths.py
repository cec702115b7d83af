"""A worker that dies (killed, out of memory) fails only the task it was running; the
tasks that never started, or were merely running beside it, run again on a fresh pool."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from ssa.study.engine import Engine, run_tasks
from ssa.study.pool import MAX_WORKER_DEATHS


def die_on(item):
    """Kill the worker for the items named 'kill'; 'kill-once:<file>' dies only on the first try."""
    kind, _, arg = item.partition(":")
    if kind == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if kind == "kill-once" and not Path(arg).exists():
        Path(arg).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return item


def test_a_task_that_kills_its_worker_fails_alone():
    items = [f"ok{i}" for i in range(6)]
    items.insert(2, "kill")
    outcomes, _ = run_tasks(die_on, items, Engine.process(2, start_method="fork"))
    assert [o.ok for o in outcomes] == [item != "kill" for item in items]
    bad = outcomes[2]
    assert "died" in bad.error and f"{MAX_WORKER_DEATHS} times" in bad.error
    assert [o.value for o in outcomes if o.ok] == [i for i in items if i != "kill"]


def test_a_worker_killed_once_from_outside_costs_no_run(tmp_path):
    items = [f"ok{i}" for i in range(5)] + [f"kill-once:{tmp_path / 'flag'}"]
    outcomes, _ = run_tasks(die_on, items, Engine.process(2, start_method="fork"))
    assert all(o.ok for o in outcomes) and [o.value for o in outcomes] == items


_NO_GUARD = """
import warnings
from ssa.scenario import load_scenario
from ssa.study import Engine, StudyWarning, run_study

warnings.simplefilter("always", StudyWarning)
s = load_scenario("sbss-paper").with_overrides(duration_s=600)
res = run_study(s, runs=2, engine=Engine.process(2))   # no `if __name__ == "__main__":`
print("statuses", sorted(set(res.table["status"].tolist())))
"""


def test_a_script_without_the_main_guard_fails_its_runs_saying_why(tmp_path):
    """Workers start by importing the main module; a script that calls run_study at its top
    level makes every worker die at start-up (Python refuses a pool during bootstrapping).
    That failed no task, so the tasks went again on a fresh pool, for ever (about 2,000
    workers in 40 s, seen in a trial). Now two such pools in a row fail the runs, saying
    what to change; the timeout only guards against the old endless loop."""
    import subprocess
    import sys

    script = tmp_path / "noguard.py"
    script.write_text(_NO_GUARD)
    p = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "statuses ['failed']" in p.stdout
    assert "StudyWarning: 2 of 2 runs failed" in p.stderr
    assert 'must call it under `if __name__ == "__main__":`' in p.stderr
    assert p.stderr.count("Traceback") <= 2 * MAX_WORKER_DEATHS  # one per dead worker, not thousands
