"""Engines give identical tables; failed runs are reported with their seed; grid study in chunks.

One small study (scenario_small, 31 steps, 3 runs x 2 gamma values, recordings on, one
recording path blocked by a directory so that run fails inside its worker) runs once
per engine: serial, a process pool of 2 workers and a Dask LocalCluster of 2 workers on
127.0.0.1.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from ssa.sim.build import build_world
from ssa.study.gridstudy import run_grid_study
from ssa.scenario import load_scenario, scenario_with
from ssa.sim.loop import simulate
from ssa.study import (
    Engine,
    RunTask,
    StudyWarning,
    execute_run,
    plan_study,
    run_grid_study_engine,
    run_plan,
    run_seeds,
    run_study,
    run_tasks,
    Table,
)
from ssa.errors import InputError
from ssa.sim.summary import object_statuses

SMALL = Path(__file__).resolve().parents[1] / "data" / "scenario_small.toml"
RUNS = 3
SWEEP = ["decision.gamma=0.02,0.2"]
BLOCKED = (1, 2)  # (point, run) whose recording path is taken by a directory


@pytest.fixture(scope="module")
def record_dir(tmp_path_factory):
    """One directory for every engine (the error text names the blocked path)."""
    return tmp_path_factory.mktemp("records")


def _study(engine: Engine, record_dir: Path):
    scenario = load_scenario(SMALL).with_overrides(duration_s=1800.0)
    plan = plan_study(scenario, RUNS, SWEEP, master_seed=11, record_dir=record_dir, overwrite=True,
                      series_points=4)
    task = next(t for t in plan.tasks if (t.point, t.run) == BLOCKED)
    os.makedirs(task.record_path, exist_ok=True)
    return run_plan(plan, engine)


def _same(a, b) -> list[str]:
    """Columns whose values differ (NaN equals NaN); [] when the tables are identical."""
    if a.columns != b.columns or len(a) != len(b):
        return ["<columns or length>"]
    return [c for c in a.columns if not Table({c: a[c]}).equals(Table({c: b[c]}))]


@pytest.fixture(scope="module")
def serial(record_dir):
    return _study(Engine.serial(), record_dir)


@pytest.fixture(scope="module")
def pool(record_dir):
    return _study(Engine.process(2), record_dir)


@pytest.fixture(scope="module")
def dask_local(record_dir):
    pytest.importorskip("distributed")
    return _study(Engine.dask_local(2), record_dir)


def test_table_shape_and_keys(serial):
    t = serial.table
    assert len(t) == 2 * RUNS
    assert t.columns[:6] == ["point", "run", "seed", "decision.gamma", "status", "error"]
    assert list(t["point"]) == [0, 0, 0, 1, 1, 1] and list(t["run"]) == [0, 1, 2] * 2
    assert list(t["decision.gamma"]) == [0.02] * 3 + [0.2] * 3
    seeds = run_seeds(11, RUNS)
    assert list(t["seed"]) == seeds * 2  # the same R seeds at every point
    assert np.all(t["steps"][t["status"] == "ok"] == 31)


def test_failed_run_reported_with_seed_and_the_rest_finish(serial):
    t = serial.table
    failed = serial.failed
    assert serial.n_failed == 1 and len(failed) == 1
    assert (failed["point"][0], failed["run"][0]) == BLOCKED
    assert failed["seed"][0] == run_seeds(11, RUNS)[BLOCKED[1]]
    assert failed["decision.gamma"][0] == 0.2
    assert "directory" in failed["error"][0]
    assert math.isnan(failed["missed"][0])
    ok = t["status"] == "ok"
    assert ok.sum() == 2 * RUNS - 1 and np.all(np.isfinite(t["J_mean"][ok]))
    assert set(t["error"][ok]) == {""}
    agg = serial.aggregate()
    assert list(agg["runs"]) == [3, 3] and list(agg["failed"]) == [0, 1]
    assert list(agg["missed_n"]) == [3, 2]


def test_recordings_written_for_the_runs_that_finished(serial):
    from ssa.io.writer import read_messages

    paths = [Path(t.record_path) for t in serial.plan.tasks]
    done = [p for p, t in zip(paths, serial.plan.tasks) if (t.point, t.run) != BLOCKED]
    assert all(p.is_file() for p in done)
    steps = [m for m in read_messages(done[0], topics=["/ssa/metrics"])]
    assert len(steps) == 31


def test_process_pool_identical(serial, pool):
    assert _same(pool.table, serial.table) == []
    assert pool.table.equals(serial.table)
    assert pool.series.equals(serial.series)
    assert pool.report.workers == 2
    pids = {int(w.split(":")[1]) for w in pool.timings["worker"]}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2  # both usually; one may finish its warm-up first


def test_dask_local_cluster_identical(serial, dask_local):
    assert _same(dask_local.table, serial.table) == []
    assert dask_local.table.equals(serial.table)
    assert dask_local.series.equals(serial.series)
    assert dask_local.report.workers == 2
    workers = set(dask_local.timings["worker"])
    assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)  # loopback only


def test_series_long_format(serial):
    s = serial.series
    assert s.columns == ["point", "run", "seed", "decision.gamma", "step", "t_s", "J_mean", "J_max",
                         "observations", "errors"]
    assert len(s) == 4 * (2 * RUNS - 1)  # 4 samples per finished run
    first = s.select((s["point"] == 0) & (s["run"] == 0))
    assert list(first["step"]) == [0, 10, 20, 30] and list(first["t_s"]) == [0.0, 600.0, 1200.0, 1800.0]
    row = serial.table.select((serial.table["point"] == 0) & (serial.table["run"] == 0))
    assert first["J_mean"][-1] == row["J_mean"][0]  # last sample = final J


def test_execute_run_is_the_direct_run():
    scenario = load_scenario(SMALL).with_overrides(duration_s=900.0)
    out = execute_run(RunTask(0, 0, 4242, scenario.to_toml()))
    world, _ = build_world(scenario_with(scenario, {"simulation.seed": 4242}))
    res = simulate(world)
    m = res.metrics
    assert out.row["missed"] == m["missed"][-1].sum() and out.row["observations"] == m["n_obs_total"][-1].sum()
    assert out.row["J_max"] == m["J"][-1].max()
    for i, sid in enumerate(res.sensor_ids):
        assert out.row[f"s{sid}_J"] == m["J"][-1, i]
    st = {s.id: s for s in object_statuses(world, res)}
    for oid in (1, 2):
        fc = st[oid].first_correct_s
        assert (math.isnan(out.row[f"o{oid}_first_correct_s"]) if fc is None else out.row[f"o{oid}_first_correct_s"] == fc)


def test_sbss_geo_objects_match_the_seed():
    """5 h of sbss-paper: O2 (GEO, only V1 sees it) first viewed at 3 h 50 min (seed 5.4.4);
    O1 (GEO, under V2) decided correctly by V2 long before; both end decided correctly."""
    scenario = load_scenario("sbss-paper").with_overrides(duration_s=5 * 3600.0)
    # the file's seed: one where V2's first looks at O1 are not misleading (see its comment)
    row = execute_run(RunTask(0, 0, scenario.simulation.seed, scenario.to_toml())).row
    assert abs(row["o2_first_view_s"] - (3 * 3600 + 50 * 60)) <= 60.0
    assert row["o1_first_view_s"] == 0.0 and row["o1_first_correct_s"] < 3600.0
    assert row["geo_objects"] == 2.0
    assert row["o1_final_correct"] == 1.0


def test_run_tasks_order_and_errors_on_a_pool():
    outs, _ = run_tasks(time.sleep, [0.4, 0.0, 0.1, 0.0], Engine.process(2))
    assert [o.index for o in outs] == [0, 1, 2, 3] and all(o.ok for o in outs)
    assert outs[0].t_end > outs[1].t_end  # completed out of order, returned in order
    outs, _ = run_tasks(math.sqrt, [4.0, -1.0, 9.0], Engine.serial())
    assert [o.value for o in outs] == [2.0, None, 3.0]
    assert not outs[1].ok and outs[1].error == "ValueError: math domain error" and "Traceback" in outs[1].traceback


def test_dead_worker_is_a_failed_task_not_a_hang():
    outs, _ = run_tasks(os._exit, [3], Engine.process(1))
    assert not outs[0].ok and "BrokenProcessPool" in outs[0].error


def test_run_study_warns_about_failures(tmp_path, monkeypatch):
    seeds = run_seeds(5, 3)
    from ssa.sim import loop as simulation

    orig = simulation.simulate

    def flaky(world, **kw):
        if world.seed == seeds[1]:
            raise RuntimeError("injected failure")
        return orig(world, **kw)

    monkeypatch.setattr(simulation, "simulate", flaky)
    scenario = load_scenario(SMALL).with_overrides(duration_s=600.0)
    with pytest.warns(StudyWarning, match=f"seed {seeds[1]}: RuntimeError: injected failure"):
        res = run_study(scenario, 3, engine=Engine.serial(), master_seed=5)
    assert list(res.table["status"]) == ["ok", "failed", "ok"]


def test_engines_name_their_own_parameters():
    with pytest.raises(InputError, match="^workers must be a positive integer"):
        Engine.process(0)
    with pytest.raises(InputError, match="^address: "):
        Engine.dask("  ")
    with pytest.raises(InputError, match="^connect_timeout_s: "):
        Engine.dask("tcp://127.0.0.1:1", connect_timeout_s=0)
    assert Engine.dask("tcp://127.0.0.1:1", 2.5).connect_timeout_s == 2.5
    assert Engine.process(8).pool_size(3) == 3


def test_grid_study_in_chunks_equals_the_direct_call():
    kw = dict(steps=120, policies=("sequential", "fixed-2"))
    direct = run_grid_study(7, 3, **kw)
    chunked = run_grid_study_engine(7, 3, chunk_runs=3, engine=Engine.serial(), **kw)
    assert chunked.to_csv() == direct.to_csv()
    direct.wall_time_s = chunked.wall_time_s = float("nan")
    assert chunked.to_markdown() == direct.to_markdown()
    for name in kw["policies"]:
        a, b = direct.outcomes[name], chunked.outcomes[name]
        assert np.array_equal(a.events, b.events) and np.array_equal(a.positions, b.positions)


def test_grid_study_chunks_on_a_pool():
    kw = dict(steps=60, policies=("sequential",))
    direct = run_grid_study(4, [1, 2], **kw)
    chunked = run_grid_study_engine(4, [1, 2], chunk_runs=1, engine=Engine.process(2), **kw)
    assert chunked.to_csv() == direct.to_csv()


def test_sensor_count_sweep_columns_union():
    scenario = load_scenario(SMALL).with_overrides(duration_s=300.0)
    res = run_study(scenario, 1, ["sensors.count=1,2"], engine=Engine.serial())
    t = res.table
    assert list(t["sensors.count"]) == [1, 2]
    assert math.isnan(t["s2_J"][0]) and np.isfinite(t["s2_J"][1])
    assert t["observations"][0] == t["s1_observations"][0]
    assert t["observations"][1] == t["s1_observations"][1] + t["s2_observations"][1]


def test_population_redrawn_per_run_seed():
    """Different seeds draw different populations (scenario_small has 5 random GEO objects)."""
    scenario = load_scenario(SMALL).with_overrides(duration_s=300.0)
    plan = plan_study(scenario, 2, master_seed=3)
    from ssa.sim.factories import objects_at_epoch
    from ssa.study.runs import run_scenario

    a, b = (objects_at_epoch(run_scenario(t.scenario_text, t.seed)) for t in plan.tasks)
    assert a.ids.tolist() == b.ids.tolist() and not np.array_equal(a.anomaly_rad, b.anomaly_rad)


@pytest.mark.parametrize("call, words", [
    (lambda: run_study("geo-belt", runs=1, engine="serial"), "engine: 'serial'; expected an Engine: Engine.serial()"),
    (lambda: run_study(3.5, runs=1), "scenario: 3.5 (float); expected a Scenario, a scenario file path"),
])
def test_a_wrong_type_of_argument_is_named(call, words):
    from ssa.errors import InputError

    with pytest.raises(InputError) as info:
        call()
    assert str(info.value).startswith(words), str(info.value)


def test_simulate_names_a_scenario_of_the_wrong_type():
    import ssa
    from ssa.errors import InputError

    with pytest.raises(InputError, match=r"^scenario: 42 \(int\); expected a Scenario, a scenario file path, a "
                                         r"built-in name or a World"):
        ssa.simulate(42)



def test_shared_observations_and_all_correct_time_read_back_from_the_recordings(tmp_path):
    """observations_shared is what the recording's /ssa/metrics say the sensors absorbed
    beyond their own looks (n_fused_step - n_obs_step, read with the plain mcap reader);
    all_correct_s is the last object's first correct time, NaN where some object has none
    (leo-meo-mix, 1 h: its sensors link, and some objects are never seen that soon)."""
    import math

    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    scenario = load_scenario("leo-meo-mix").with_overrides(duration_s=3600.0)
    res = run_plan(plan_study(scenario, 2, ["sensors.count=3,4"], master_seed=5, record_dir=tmp_path), Engine.serial())
    assert res.n_failed == 0
    for k, task in enumerate(res.plan.tasks):
        with open(task.record_path, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            shared = sum(s.n_fused_step - s.n_obs_step for _, _, _, msg in reader.iter_decoded_messages(
                topics=["/ssa/metrics"]) for s in msg.sensors)
        row = {c: res.table[c][k] for c in ("point", "run", "observations_shared", "all_correct_s", "objects",
                                            "objects_correct", "first_correct_mean_s")}
        assert (row["point"], row["run"]) == (task.point, task.run)
        assert row["observations_shared"] == shared
        if row["objects_correct"] == row["objects"]:
            assert row["all_correct_s"] >= row["first_correct_mean_s"]
        else:
            assert math.isnan(row["all_correct_s"])
    assert any(res.table["observations_shared"] > 0)


def test_all_correct_time_on_sbss_paper_waits_for_v1s_first_look_at_o2():
    """sbss-paper's objects are all explicit: all_correct_s is the latest o<id>_first_correct_s.
    O2 is seen only by V1, whose field of regard first takes in O2's cell at 3 h 50 min
    (the seed's time, 5.4.4): no run can classify every object before 13,800 s."""
    scenario = load_scenario("sbss-paper").with_overrides(duration_s=6 * 3600.0)
    res = run_plan(plan_study(scenario, 2, master_seed=5), Engine.serial())
    firsts = [c for c in res.table.columns if c.startswith("o") and c.endswith("_first_correct_s")]
    for k in range(len(res.table)):
        assert res.table["objects_correct"][k] == 4
        assert res.table["all_correct_s"][k] == max(res.table[c][k] for c in firsts) >= 13800.0
