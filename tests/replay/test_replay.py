"""ssa.replay against the simulation itself: maps, series, metrics, tracks, outcomes, truncation.

The reference is a run of ``tests/data/scenario_small.toml`` driven step by step with
``Simulation``, keeping every map and every ``StepRecord`` while the same records go to
a ``Recorder``; the replayed values must equal them exactly (float64 bits).
"""

from __future__ import annotations

import csv
import dataclasses
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ssa.core.belief import entropy, probabilities
from ssa.errors import InputError
from ssa.io.files import partial_path
from ssa.io.writer import Recorder, rebuild_belief
from ssa.replay import RecordingError, RecordingWarning, open_recording
from ssa.sim.loop import METRIC_NAMES, Simulation

EXTRA_KEYFRAME = 41  # the loop may pass full maps on any step; the replay must use them


@dataclasses.dataclass(repr=False)
class Run:
    path: Path
    world: object
    records: list  # StepRecord per step
    maps: np.ndarray  # (T, S, N, K) the simulator's maps after each step
    outcomes: list  # ObjectOutcome at the end
    first_correct_by: np.ndarray  # (No, S)
    partial: dict  # step -> (bytes of the partial file after that step, outcomes then)

    def __repr__(self) -> str:
        return f"Run({self.path.name})"


def _simulate(small_world, tmp: Path, name: str, keyframe_every: int = 17, chunk_size: int = 8192, snapshot_steps=(),
              time_of=None) -> Run:
    """Run the ``small_world`` fixture's (World, RunInfo) step by step, recording it to ``tmp / name``."""
    world, run = small_world
    world = dataclasses.replace(world, keyframe_every=keyframe_every)
    run = dataclasses.replace(run, keyframe_every=keyframe_every)
    path = tmp / name
    sim = Simulation(world)
    rec = Recorder(path, run, flush_seconds=0 if snapshot_steps else None, chunk_size=chunk_size)
    records, maps, partial = [], [], {}
    for k in range(world.n_steps):
        r = sim.step(want_record=True, want_beliefs=rec.keyframe_due(k) or k == EXTRA_KEYFRAME)
        if time_of is not None:
            r = dataclasses.replace(r, t_s=time_of(k))
        rec.write_step(r)
        records.append(r)
        maps.append(probabilities(sim.logp).reshape(sim.S, sim.N, sim.K))
        if k in snapshot_steps:
            partial[k] = (rec.partial_path.read_bytes(), sim.outcomes())
    rec.close(outcomes=sim.outcomes())
    return Run(path, world, records, np.stack(maps), sim.outcomes(), sim.times.first_correct_by.copy(), partial)


@pytest.fixture(scope="module")
def small(tmp_path_factory, small_world) -> Run:
    return _simulate(small_world, tmp_path_factory.mktemp("replay"), "small.mcap", snapshot_steps=(0, 30, 77))


@pytest.fixture(scope="module")
def rec(small):
    with open_recording(small.path) as r:
        yield r


# -- static facts ----------------------------------------------------------------------


def test_static_facts_match_the_world(small, rec):
    w = small.world
    assert rec.status == "completed" and not rec.truncated
    assert rec.n_steps == w.n_steps and rec.n_steps_planned == w.n_steps
    np.testing.assert_array_equal(rec.steps, np.arange(w.n_steps))
    np.testing.assert_array_equal(rec.t_s, w.times())
    assert rec.time_span_s == w.times()[-1]
    assert rec.step_s == w.step_s and rec.epoch_ns == w.epoch_ns
    assert (rec.n_cells, rec.n_states) == (w.grid.n_cells, 3)
    assert (rec.n_rings, rec.n_sectors) == (6, 8)
    np.testing.assert_array_equal(rec.r_inner_km, w.grid.r_inner)
    np.testing.assert_array_equal(rec.theta_end_rad, w.grid.theta_end)
    np.testing.assert_array_equal(rec.prior, w.prior)
    np.testing.assert_array_equal(rec.sensor_ids, w.sensors.ids)
    assert [s.kind for s in rec.sensors] == list(w.sensors.kinds)
    np.testing.assert_array_equal(np.stack([s.likelihood for s in rec.sensors]), w.sensors.likelihood)
    np.testing.assert_array_equal(rec.object_ids, w.object_ids)
    np.testing.assert_array_equal(rec.object_labels, w.object_labels)
    assert rec.seed == w.seed and rec.scenario_name == "small"
    assert rec.scenario_text == w.metadata["scenario"]
    assert rec.version == w.metadata["version"]
    expected_kf = sorted({*range(0, w.n_steps, 17), EXTRA_KEYFRAME})
    np.testing.assert_array_equal(rec.keyframe_steps, expected_kf)


def test_scenario_table_reads_the_recorded_scenario(small, rec, monkeypatch):
    import tomllib

    written = tomllib.loads(small.world.metadata["scenario"])
    assert written and all(rec.scenario_table(name) == table for name, table in written.items()
                           if isinstance(table, dict))
    assert rec.scenario_table("simulation") == written["simulation"]
    assert rec.scenario_table("no-such-table") is None
    monkeypatch.setitem(rec.metadata, "scenario", "[simulation\nbroken = ")  # a foreign writer's text
    assert rec.scenario_table("simulation") is None
    monkeypatch.setitem(rec.metadata, "scenario", "simulation = 3")  # a value, not a table
    assert rec.scenario_table("simulation") is None


# -- beliefs ---------------------------------------------------------------------------


def test_map_at_every_step_equals_the_simulators(small, rec):
    for k in range(rec.n_steps):
        for s, sid in enumerate(rec.sensor_ids):
            np.testing.assert_array_equal(rec.belief(int(sid), k), small.maps[k, s], err_msg=f"step {k}")
        np.testing.assert_array_equal(rec.beliefs(k), small.maps[k])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_map_at_a_random_step_and_sensor_equals_the_simulators(small, rec, data):
    k = data.draw(st.integers(0, rec.n_steps - 1))
    s = data.draw(st.integers(0, len(rec.sensor_ids) - 1))
    np.testing.assert_array_equal(rec.belief(int(rec.sensor_ids[s]), k), small.maps[k, s])


def test_iter_beliefs_matches_the_simulator_and_the_plain_scan(small, rec):
    got = {k: m.copy() for k, m in rec.iter_beliefs(start=20, stop=60)}
    assert sorted(got) == list(range(20, 61))
    for k, m in got.items():
        np.testing.assert_array_equal(m, small.maps[k])
    with pytest.raises(InputError, match="before start"):
        rec.iter_beliefs(start=10, stop=5)
    # ssa.io.writer's linear scan (no index) agrees too
    np.testing.assert_array_equal(rec.belief(2, 99), rebuild_belief(small.path, 2, 99))


def test_deltas_alone_from_step_zero_rebuild_every_map(tmp_path, small_world):
    run = _simulate(small_world, tmp_path, "one_keyframe.mcap", keyframe_every=10_000)
    with open_recording(run.path) as r:
        np.testing.assert_array_equal(r.keyframe_steps, [0, EXTRA_KEYFRAME])
        for k in (1, 40, 42, r.n_steps - 1):
            np.testing.assert_array_equal(r.beliefs(k), run.maps[k])


def test_cell_series_equals_the_simulators_maps(small, rec):
    for cell in (0, 5, 17, rec.n_cells - 1):
        cs = rec.cell_series(cell)
        np.testing.assert_array_equal(cs.sensor_ids, rec.sensor_ids)
        np.testing.assert_array_equal(cs.probabilities, small.maps[:, :, cell].transpose(1, 0, 2))
        # entropy recomputed from p matches the belief kernel's entropy of log p
        np.testing.assert_allclose(cs.entropy, entropy(np.log(cs.probabilities)), rtol=0, atol=1e-12)
        one = rec.cell_series(cell, sensor_id=int(rec.sensor_ids[1]))
        np.testing.assert_array_equal(one.probabilities[0], cs.probabilities[1])
    batch = rec.cell_series_batch([3, 9, 3])
    assert sorted(batch) == [3, 9]
    np.testing.assert_array_equal(batch[9].probabilities, rec.cell_series(9).probabilities)


def test_cell_activity_equals_the_step_records(small, rec):
    cell = 20
    act = rec.cell_activity(cell)
    for k, r in enumerate(small.records):
        for s, ss in enumerate(r.sensors):
            assert act.in_view[s, k] == (cell in ss.field_of_regard)
            hit = np.flatnonzero(ss.observed == cell)
            assert act.looks[s, k] == (ss.values[hit[0]] if len(hit) else -1)
            hit = np.flatnonzero(ss.decided_cells == cell)
            assert act.decision[s, k] == (ss.decisions[hit[0]] if len(hit) else -1)
    assert act.looks.max() >= 0, "the chosen cell should have been looked at"


# -- per-step topics -------------------------------------------------------------------


def test_metrics_equal_the_loops(small, rec):
    m = rec.metrics()
    np.testing.assert_array_equal(m.t_s, rec.t_s)
    for name in METRIC_NAMES:
        expected = np.stack([getattr(r.metrics, name) for r in small.records])
        np.testing.assert_array_equal(m[name], expected, err_msg=name)
    np.testing.assert_array_equal(m.shared_cells, [r.metrics.shared_cells for r in small.records])
    errs = rec.decision_errors()
    np.testing.assert_array_equal(errs["false"], m["false"])
    assert m["n_obs_total"][-1].sum() > 0


def test_tracks_and_earth_angle_equal_the_records(small, rec):
    tr = rec.truth_tracks()
    np.testing.assert_array_equal(tr.r, np.stack([r.object_r for r in small.records], axis=1))
    np.testing.assert_array_equal(tr.v, np.stack([r.object_v for r in small.records], axis=1))
    np.testing.assert_array_equal(tr.cells, np.stack([r.object_cells for r in small.records], axis=1))
    np.testing.assert_array_equal(tr.labels, small.world.object_labels)
    sn = rec.sensor_tracks()
    np.testing.assert_array_equal(sn.r, np.stack([r.sensor_r for r in small.records], axis=1))
    assert sn.kinds == ("space", "ground")
    np.testing.assert_array_equal(rec.earth_angle(), [r.earth_angle_rad for r in small.records])
    # the ground sensor turns with the Earth: its inertial angle minus theta_E is constant
    ground = sn.r[1]
    fixed = np.arctan2(ground[:, 1], ground[:, 0]) - rec.earth_angle()
    np.testing.assert_allclose(np.angle(np.exp(1j * (fixed - fixed[0]))), 0, atol=1e-9)


def test_step_view_equals_the_record(small, rec):
    k = 33
    v, r = rec.step_view(k), small.records[k]
    assert v.step == k and v.t_s == r.t_s and v.earth_angle_rad == r.earth_angle_rad
    for s, sid in enumerate(rec.sensor_ids.tolist()):
        ss = r.sensors[s]
        np.testing.assert_array_equal(v.fields_of_regard[sid], ss.field_of_regard)
        np.testing.assert_array_equal(v.observed[sid][0], ss.observed)
        np.testing.assert_array_equal(v.observed[sid][1], ss.values)
        np.testing.assert_array_equal(v.decisions[sid][0], ss.decided_cells)
        np.testing.assert_array_equal(v.decisions[sid][1], ss.decisions)
        np.testing.assert_array_equal(v.changed[sid][0], ss.changed_cells)
        np.testing.assert_array_equal(v.changed[sid][1], ss.changed_probs)
    np.testing.assert_array_equal(v.links.reshape(-1, 2), r.links.reshape(-1, 2))
    np.testing.assert_array_equal(v.object_r, r.object_r)
    np.testing.assert_array_equal(v.object_cells, r.object_cells)
    np.testing.assert_array_equal(v.sensor_r, r.sensor_r)
    for name in METRIC_NAMES:
        np.testing.assert_array_equal(v.metrics[name], getattr(r.metrics, name))


def test_object_outcomes_from_the_summary_and_recomputed_agree_with_the_loop(small, rec):
    assert rec.object_outcomes() == small.outcomes
    assert rec.object_outcomes("summary") == small.outcomes
    assert rec.object_outcomes("recompute") == small.outcomes  # an independent path: per-step messages
    np.testing.assert_array_equal(rec.first_correct_by_sensor(), small.first_correct_by)
    assert any(o.first_correct_s is not None for o in small.outcomes)


def test_summary_rows(small, rec):
    s = rec.summary()
    last = small.records[-1].metrics
    assert s.status == "completed" and s.n_steps == rec.n_steps and s.last_step == rec.n_steps - 1
    assert [r.id for r in s.sensors] == rec.sensor_ids.tolist()
    assert [r.n_obs_total for r in s.sensors] == last.n_obs_total.tolist()
    assert [r.J for r in s.sensors] == last.J.tolist()
    assert [r.false for r in s.sensors] == last.false.tolist()
    assert s.outcomes_source == "summary"
    assert [o.first_correct_s for o in s.objects] == [o.first_correct_s for o in small.outcomes]
    assert [o.geo for o in s.objects][:2] == [True, False]  # object 1 on GEO, object 2 at 26,560 km


# -- CSV -------------------------------------------------------------------------------


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_csv_exports_have_a_header_with_units_and_round_trip(rec, tmp_path):
    m = rec.metrics()
    m.to_csv(tmp_path / "m.csv")
    header, rows = _read_csv(tmp_path / "m.csv")
    assert header[:4] == ["step", "t [s]", "sensor_id", "J [1]"] and header[-1] == "shared_cells"
    S = len(rec.sensor_ids)
    assert len(rows) == rec.n_steps * S
    J = np.array([float(r[3]) for r in rows]).reshape(rec.n_steps, S)
    np.testing.assert_array_equal(J, m["J"])  # repr floats: exact
    total = np.array([int(r[header.index("n_obs_total")]) for r in rows]).reshape(rec.n_steps, S)
    np.testing.assert_array_equal(total, m["n_obs_total"])

    cs = rec.cell_series(5)
    cs.to_csv(tmp_path / "c.csv")
    header, rows = _read_csv(tmp_path / "c.csv")
    assert header == ["step", "t [s]", "sensor_id", "cell", "P(X=0)", "P(X=1)", "P(X=2)", "H [nat]"]
    p = np.array([[float(x) for x in r[4:7]] for r in rows]).reshape(S, rec.n_steps, 3)
    np.testing.assert_array_equal(p, cs.probabilities)
    assert {int(r[2]) for r in rows} == set(rec.sensor_ids.tolist())

    rec.truth_tracks().to_csv(tmp_path / "t.csv")
    header, rows = _read_csv(tmp_path / "t.csv")
    assert header == ["step", "t [s]", "id", "label", "x [km]", "y [km]", "vx [km/s]", "vy [km/s]", "cell"]
    assert len(rows) == rec.n_steps * len(rec.object_ids)
    rec.cell_activity(5).to_csv(tmp_path / "a.csv")
    assert _read_csv(tmp_path / "a.csv")[0][-3:] == ["in_view", "look", "decision"]
    with pytest.raises(InputError, match="directory"):
        m.to_csv(tmp_path)


@pytest.mark.parametrize("path, words", [(None, "path: None; expected a path"), (123, "path: 123; expected a path"),
                                         ("", "path: '' is empty")])
def test_open_recording_names_a_bad_path(path, words):
    with pytest.raises(RecordingError, match=rf"^{re.escape(words)}"):
        open_recording(path)


def test_csv_exports_never_replace_a_recording_and_an_existing_file_only_when_told(small, tmp_path):
    import shutil

    recording = tmp_path / "r.mcap"
    shutil.copy(small.path, recording)
    before = recording.read_bytes()
    with open_recording(recording) as r:
        m, cs = r.metrics(), r.cell_series(5)
        for query in (m, cs, r.truth_tracks(), r.cell_activity(5)):
            for overwrite in (False, True):
                with pytest.raises(InputError, match=r"^path: .*r.mcap"):
                    query.to_csv(recording, overwrite=overwrite)
        with pytest.raises(InputError, match=r"^path: '' is empty"):
            m.to_csv("")
        out = tmp_path / "m.csv"
        out.write_text("a user's table")
        with pytest.raises(InputError, match=r"^path: .*m.csv' exists"):
            m.to_csv(out)
        assert out.read_text() == "a user's table"
        m.to_csv(out, overwrite=True)
        assert out.read_text().startswith("step,t [s],sensor_id,J [1]")
    assert recording.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "r.mcap"]  # no temporary file left


# -- statuses, truncation ---------------------------------------------------------------


def test_killed_run_opens_with_a_warning_and_replays_what_was_flushed(small, tmp_path):
    for k, (data, outcomes) in small.partial.items():
        path = tmp_path / f"killed{k}.mcap"
        path.write_bytes(data)
        with pytest.warns(RecordingWarning, match=rf"truncated.*steps 0\.\.{k} readable"):
            r = open_recording(path)
        with r:
            assert r.status == "truncated" and r.truncated and r.n_steps == k + 1
            np.testing.assert_array_equal(r.steps, np.arange(k + 1))
            np.testing.assert_array_equal(r.beliefs(k), small.maps[k])
            np.testing.assert_array_equal(r.metrics()["J"], np.stack([x.metrics.J for x in small.records[:k + 1]]))
            assert r.object_outcomes() == outcomes  # no summary topic: recomputed from the steps
            assert r.summary().outcomes_source == "recomputed"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frac=st.floats(0.0, 1.0))
def test_file_cut_anywhere_is_refused_or_replays_a_prefix_exactly(small, tmp_path_factory, frac):
    data = small.path.read_bytes()
    cut = int(frac * (len(data) - 1))
    path = tmp_path_factory.mktemp("cut") / "cut.mcap"
    path.write_bytes(data[:cut])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        try:
            r = open_recording(path)
        except RecordingError:
            return
    with r:
        n = r.n_steps
        np.testing.assert_array_equal(r.steps, np.arange(n))
        assert r.truncated or n == len(small.records)  # a cut footer alone loses nothing
        if n:
            k = n - 1
            np.testing.assert_array_equal(r.beliefs(k), small.maps[k])
            np.testing.assert_array_equal(r.metrics()["n_obs_total"],
                                          np.stack([x.metrics.n_obs_total for x in small.records[:n]]))


def test_interrupted_status_and_failed_runs(tmp_path, small_world):
    world, run = small_world
    sim = Simulation(world)
    rec = Recorder(tmp_path / "int.mcap", run, flush_seconds=None)
    for k in range(5):
        rec.write_step(sim.step(want_record=True, want_beliefs=rec.keyframe_due(k)))
    rec.close(interrupted=True)
    with open_recording(tmp_path / "int.mcap") as r:
        assert r.status == "interrupted" and r.n_steps == 5 and not r.truncated
    sim = Simulation(world)
    with pytest.raises(RuntimeError):
        with Recorder(tmp_path / "fail.mcap", run, flush_seconds=None) as rec:
            for k in range(3):
                rec.write_step(sim.step(want_record=True, want_beliefs=rec.keyframe_due(k)))
            raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["int.mcap"]  # a failed run keeps nothing


def test_times_off_the_step_grid_take_step_numbers_from_the_records(tmp_path, small_world):
    run = _simulate(small_world, tmp_path, "odd.mcap", time_of=lambda k: 60.0 * k + 0.25 * (k % 3))
    with open_recording(run.path) as r:
        np.testing.assert_array_equal(r.steps, np.arange(r.n_steps))
        np.testing.assert_allclose(r.t_s, [x.t_s for x in run.records], atol=1e-9)
        np.testing.assert_array_equal(r.metrics().t_s, [x.t_s for x in run.records])
        np.testing.assert_array_equal(r.beliefs(50), run.maps[50])


# -- damaged files ----------------------------------------------------------------------


def _summary_start(data: bytes) -> int:
    return int.from_bytes(data[-37 + 9:-37 + 17], "little")


def test_damaged_summary_falls_back_to_the_data_section(small, tmp_path):
    data = bytearray(small.path.read_bytes())
    data[_summary_start(bytes(data)) + 20] ^= 0xFF  # the summary CRC no longer matches
    path = tmp_path / "badsummary.mcap"
    path.write_bytes(bytes(data))
    with pytest.warns(RecordingWarning, match="summary"):
        r = open_recording(path)
    with r:
        assert r.status == "completed" and not r.truncated and r.n_steps == small.maps.shape[0]
        np.testing.assert_array_equal(r.beliefs(77), small.maps[77])


def test_corrupt_chunk_is_reported_when_read(small, tmp_path):
    data = bytearray(small.path.read_bytes())
    with open_recording(small.path) as r:
        # a chunk holding late steps' messages (its data starts ~60 bytes after the record)
        chunk = r._f.chunks[len(r._f.chunks) // 2]
    data[chunk.offset + 80] ^= 0x55
    path = tmp_path / "badchunk.mcap"
    path.write_bytes(bytes(data))
    with open_recording(path) as r:  # opening reads only the index
        r.belief(1, 0)  # the first chunks are intact
        with pytest.raises(RecordingError, match="damaged recording"):
            r.metrics()
    with open_recording(path) as r:
        with pytest.raises(RecordingError, match="damaged recording while checking the file"):
            r.verify()
    with open_recording(small.path) as r:
        assert r.verify() == sum(c.uncompressed_size for c in r._f.chunks)


def test_missing_directory_and_non_mcap_files_are_refused(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        open_recording(tmp_path / "nope.mcap")
    with pytest.raises(RecordingError, match="is a directory"):
        open_recording(tmp_path)
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        open_recording(tmp_path / "empty.mcap")
    (tmp_path / "text.mcap").write_text("name = 'scenario'\n")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        open_recording(tmp_path / "text.mcap")
    assert issubclass(RecordingError, InputError)


def _foreign_mcap(path: Path, metadata: dict | None = None, schema_name: str = "foo.Bar",
                  topic: str = "/ssa/domain") -> None:
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="other-program")
        if metadata is not None:
            w.add_metadata("ssa-sim", metadata)
        sid = w.register_schema(name=schema_name, encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        w.add_message(channel_id=cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()


def test_mcap_files_from_other_programs_are_refused(tmp_path):
    _foreign_mcap(tmp_path / "other.mcap")
    with pytest.raises(RecordingError, match="not an ssa-sim recording: no 'ssa-sim' metadata"):
        open_recording(tmp_path / "other.mcap")
    _foreign_mcap(tmp_path / "posing.mcap", metadata={"recording_format": "1"})
    with pytest.raises(RecordingError, match=r"channel /ssa/domain has schema 'foo.Bar'"):
        open_recording(tmp_path / "posing.mcap")
    _foreign_mcap(tmp_path / "future.mcap", metadata={"recording_format": "2"})
    with pytest.raises(RecordingError, match="recording format '2' is not supported"):
        open_recording(tmp_path / "future.mcap")
    _foreign_mcap(tmp_path / "flipped.mcap", metadata={"recording_formas": "1"})  # a bit flip in the key
    with pytest.raises(RecordingError, match=r"metadata record has no recording_format \(keys \['recording_formas'\]\)"
                       r": damaged, or not written by ssa-sim"):
        open_recording(tmp_path / "flipped.mcap")


def test_file_killed_before_the_configuration_is_refused(small, tmp_path):
    data = small.path.read_bytes()
    (tmp_path / "tiny.mcap").write_bytes(data[:200])
    with pytest.raises(RecordingError, match="truncated"):
        open_recording(tmp_path / "tiny.mcap")


def test_partial_file_name_of_a_running_recording_is_readable(small, tmp_path):
    # what a user finds next to the target while a run is going (or after a kill)
    data, _ = small.partial[30]
    p = partial_path(tmp_path / "live.mcap", pid=4242)
    p.write_bytes(data)
    with pytest.warns(RecordingWarning):
        r = open_recording(p)
    with r:
        assert r.n_steps == 31


# -- bad arguments ----------------------------------------------------------------------


@pytest.mark.parametrize("cell, words", [(-1, "out of range"), (48, "out of range"),
                                         (2.5, "not an integer cell index"), ("x", "not an integer cell index"),
                                         ("5", "not an integer cell index"), (None, "not an integer cell index")])
def test_cell_out_of_range_names_the_range(rec, cell, words):
    with pytest.raises(InputError, match=rf"^cell .* {words}: the recording has 48 cells \(0\.\.47\)"):
        rec.cell_series(cell)


@pytest.mark.parametrize("sensor", [3, -1, "a", 1.5])
def test_unknown_sensor_names_the_sensors(rec, sensor):
    with pytest.raises(InputError, match=r"sensor_id .* is not in the recording; its sensors are \[1, 2\]"):
        rec.belief(sensor, 3)
    with pytest.raises(InputError, match="sensors are"):
        rec.cell_series(1, sensor_id=[1, sensor])


@pytest.mark.parametrize("step, words", [(-1, "is not in the recording"), (121, "is not in the recording"),
                                         (3.5, "is not an integer step number"), ("s", "is not an integer step number")])
def test_step_out_of_range_names_the_range(rec, step, words):
    with pytest.raises(InputError, match=rf"^step .* {words}; it has steps 0\.\.120"):
        rec.belief(1, step)
    with pytest.raises(InputError, match="steps 0..120"):
        rec.step_view(step)


def test_a_bool_or_a_numeric_text_is_not_taken_for_an_integer(rec):
    """int() would read True as 1 and '3' as 3: the queries refuse them as they refuse 1.5."""
    with pytest.raises(InputError, match=r"^step '3' is not an integer step number"):
        rec.belief(1, "3")
    with pytest.raises(InputError, match=r"^sensor_id True is not in the recording"):
        rec.belief(True, 0)
    with pytest.raises(InputError, match=r"^cell '5' is not an integer cell index"):
        rec.cell_series("5")
    np.testing.assert_array_equal(rec.belief(1, 2.0), rec.belief(1, 2))  # an integral float is that integer


def test_a_sensor_given_twice_is_refused(rec):
    with pytest.raises(InputError, match=r"^sensor_id: 1 given twice in \[1, 1\]"):
        rec.beliefs(5, [1, 1])
    with pytest.raises(InputError, match=r"given twice"):
        rec.cell_series(5, sensor_id=[1, 1])


def test_copy_of_a_recording_reads_the_same(small, tmp_path):
    shutil.copy(small.path, tmp_path / "copy.mcap")
    with open_recording(tmp_path / "copy.mcap") as r:
        np.testing.assert_array_equal(r.beliefs(100), small.maps[100])


def test_metrics_have_the_same_dtypes_from_the_run_and_from_the_recording(small, rec):
    """A study written against ssa.simulate's metrics works on a recording's, and back."""
    import ssa

    from ssa.sim.loop import FLOAT_METRICS

    run = ssa.simulate(small.world)
    read = rec.metrics().arrays
    for name, values in run.metrics.items():
        assert values.dtype == read[name].dtype == (np.float64 if name in FLOAT_METRICS else np.int64), name
        np.testing.assert_array_equal(values, read[name])


def test_a_pipe_or_a_device_is_refused_not_waited_on(tmp_path):
    import os

    from tests.mutants import run_cli

    fifo = tmp_path / "feed.mcap"
    os.mkfifo(fifo)  # opening it would block until a writer came
    for path in (fifo, Path("/dev/zero")):
        with pytest.raises(RecordingError, match=r"not a regular file \(a pipe or a device\)"):
            open_recording(path)
    for argv in (["replay", str(fifo)], ["plot", str(fifo), "--figure", "map", "-o", str(tmp_path / "m.png")],
                 ["report", str(fifo), "-o", str(tmp_path / "rep")]):
        code, _out, err = run_cli(argv)
        assert code == 2 and "not a regular file" in err and "Traceback" not in err, (argv, err)
