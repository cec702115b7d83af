"""ssa.io.writer: MCAP files read back with the plain mcap reader, belief rebuild, file life."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

from ssa.io.files import partial_path
from ssa.io.writer import (METADATA_NAME, RESULT_METADATA_NAME, Recorder, array, read_messages, read_metadata,
                           rebuild_belief)
from ssa.core.records import ObjectInfo, ObjectOutcome, RunInfo, SensorInfo, SensorStep, StepMetrics, StepRecord
from ssa.io.schemas import SPEC, TOPICS, proto_text

HERE = Path(__file__).resolve().parents[1]
SCENARIO_TEXT = '[scenario]\nname = "synthetic"\n# unicode survives: \u03b8_E, \u00b5\n'


# --------------------------------------------------------------------------------
# synthetic runs (independent of the simulation loop)
# --------------------------------------------------------------------------------

def make_run(n_rings=4, n_sectors=6, S=3, No=4, K=3, n_steps=25, keyframe_every=10, seed=0) -> RunInfo:
    rng = np.random.default_rng(seed)
    edges = np.linspace(6378.137, 45000.0, n_rings + 1)
    ring = np.repeat(np.arange(n_rings), n_sectors)
    sector = np.tile(np.arange(n_sectors), n_rings)
    width = 2 * np.pi / n_sectors
    N = n_rings * n_sectors
    prior = np.tile(np.array([0.7, 0.1, 0.2])[:K] / np.array([0.7, 0.1, 0.2])[:K].sum(), (N, 1))
    lik = np.full((K, K), 0.1 / (K - 1)) + np.eye(K) * (0.9 - 0.1 / (K - 1))
    sensors = [SensorInfo(id=10 + i, kind="space" if i == 0 else "ground", name=f"s{i}",
                          max_range_km=40000.0 + i, max_half_angle_rad=1.0 + 0.1 * i, comm_range_km=1e5,
                          comm_half_angle_rad=np.pi, likelihood=lik, policy="sequential") for i in range(S)]
    objects = [ObjectInfo(id=100 + j, label=1 + j % 2, a_km=42164.17 + j, e=0.01 * j, omega_rad=0.1 * j,
                          mean_anomaly_rad=float(rng.uniform(0, 2 * np.pi))) for j in range(No)]
    return RunInfo(
        metadata={"version": "0.1.0", "seed": str(seed), "command_line": "ssa-sim run synthetic.toml",
                  "scenario": SCENARIO_TEXT},
        epoch_ns=1_700_000_000_000_000_000, step_s=10.0, n_steps=n_steps, n_states=K,
        keyframe_every=keyframe_every, r_inner_km=edges[ring], r_outer_km=edges[ring + 1],
        theta_start_rad=sector * width, theta_end_rad=(sector + 1) * width, sensors=sensors, objects=objects,
        prior=prior)


def make_steps(run: RunInfo, seed=1, n_steps=None, always_beliefs=False):
    """Yield (StepRecord, maps (S, N, K) after the step): a random but consistent trajectory.

    Each step, every sensor's belief changes in a random set of cells (new Dirichlet
    probabilities); the record lists exactly those cells, and carries the full maps on
    keyframe steps.
    """
    rng = np.random.default_rng(seed)
    S, No, N, K = len(run.sensors), len(run.objects), len(run.r_inner_km), run.n_states
    maps = np.broadcast_to(run.prior, (S, N, K)).copy()
    ids = np.array([s.id for s in run.sensors])
    n_steps = run.n_steps if n_steps is None else n_steps
    n_obs_total = np.zeros(S, dtype=np.int64)
    for k in range(n_steps):
        sensors = []
        for s in range(S):
            fov = np.sort(rng.choice(N, size=rng.integers(0, N + 1), replace=False))
            observed = np.sort(rng.choice(fov, size=rng.integers(0, len(fov) + 1), replace=False)) if len(fov) \
                else np.empty(0, dtype=np.int64)
            changed = np.sort(rng.choice(N, size=rng.integers(0, N + 1), replace=False))
            maps[s, changed] = rng.dirichlet(np.ones(K), size=len(changed))
            decided = np.sort(rng.choice(N, size=rng.integers(0, N + 1), replace=False))
            sensors.append(SensorStep(field_of_regard=fov, observed=observed,
                                      values=rng.integers(0, K, size=len(observed)), changed_cells=changed,
                                      changed_probs=maps[s, changed].copy(), decided_cells=decided,
                                      decisions=rng.integers(0, K, size=len(decided))))
        n_obs_step = np.array([len(x.observed) for x in sensors], dtype=np.int64)
        n_obs_total += n_obs_step
        metrics = StepMetrics(J=rng.uniform(0, 1, S), c_obs=rng.uniform(0, 0.1, S), n_obs_step=n_obs_step,
                              n_obs_total=n_obs_total.copy(), n_fused_step=rng.integers(0, 50, S),
                              n_decided=np.array([len(x.decided_cells) for x in sensors], dtype=np.int64),
                              missed=rng.integers(0, 5, S), false=rng.integers(0, 5, S),
                              misclassified=rng.integers(0, 5, S), shared_cells=int(rng.integers(0, 3)))
        pairs = [(a, b) for i, a in enumerate(ids) for b in ids[i + 1:] if rng.random() < 0.5]
        t = k * run.step_s
        rec = StepRecord(
            step=k, t_s=t, earth_angle_rad=7.2921150e-5 * t,
            object_ids=np.array([o.id for o in run.objects]), object_labels=np.array([o.label for o in run.objects]),
            object_r=rng.normal(0, 3e4, (No, 2)), object_v=rng.normal(0, 3, (No, 2)),
            object_cells=rng.integers(-1, N, No), sensor_ids=ids, sensor_r=rng.normal(0, 1e4, (S, 2)),
            sensor_v=rng.normal(0, 3, (S, 2)), sensors=sensors,
            links=np.array(pairs, dtype=np.int64).reshape(-1, 2), metrics=metrics,
            beliefs=maps.copy() if (always_beliefs or k % run.keyframe_every == 0) else None)
        yield rec, maps.copy()


def record_run(path, run, steps, **kw):
    with Recorder(path, run, **kw) as rec:
        for r, _maps in steps:
            rec.write_step(r)
    return path


def plain_messages(path):
    """(topic, schema name, log_time, decoded) with nothing but mcap + mcap_protobuf."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [(c.topic, s.name, m.log_time, d) for s, c, m, d in reader.iter_decoded_messages(log_time_order=False)]


@pytest.fixture
def run():
    return make_run()


# --------------------------------------------------------------------------------
# read back with the plain reader
# --------------------------------------------------------------------------------

def test_plain_reader_decodes_every_message_with_documented_names(tmp_path, run):
    steps = list(make_steps(run))
    path = record_run(tmp_path / "r.mcap", run, steps)
    msgs = plain_messages(path)
    assert all(d is not None for *_, d in msgs)
    assert {(t, s) for t, s, _, _ in msgs} == {(t, f"ssa_sim.{m}") for t, m in TOPICS.items()}
    counts = {t: sum(1 for x in msgs if x[0] == t) for t in TOPICS}
    assert counts == {"/ssa/domain": 1, "/ssa/config": 1, "/ssa/truth": 25, "/ssa/sensors": 25, "/ssa/links": 25,
                      "/ssa/belief": 25, "/ssa/belief_keyframe": 3, "/ssa/decisions": 25, "/ssa/metrics": 25,
                      "/ssa/summary": 1}
    truth = [d for t, _, _, d in msgs if t == "/ssa/truth"]
    assert [d.step for d in truth] == list(range(25))
    assert [d.step for t, _, _, d in msgs if t == "/ssa/belief_keyframe"] == [0, 10, 20]
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(msgs)
        assert summary.chunk_indexes  # indexed
    assert meta[METADATA_NAME]["scenario"] == SCENARIO_TEXT
    assert meta[METADATA_NAME]["seed"] == "0" and meta[METADATA_NAME]["command_line"] == "ssa-sim run synthetic.toml"
    assert meta[RESULT_METADATA_NAME]["status"] == "completed"
    assert meta[RESULT_METADATA_NAME]["steps_written"] == "25"
    # the streaming reader with data-section CRC validation also accepts the whole file
    with open(path, "rb") as fh:
        n = sum(1 for _ in NonSeekingReader(fh, validate_crcs=True).iter_messages(log_time_order=False))
    assert n == len(msgs)


def test_values_round_trip_exactly(tmp_path, run):
    steps = list(make_steps(run))
    path = record_run(tmp_path / "r.mcap", run, steps)
    by_topic: dict[str, list] = {}
    for topic, _s, log_time, d in plain_messages(path):
        by_topic.setdefault(topic, []).append((log_time, d))
    N, K = len(run.r_inner_km), run.n_states
    (_, dom), = by_topic["/ssa/domain"]
    assert (dom.n_cells, dom.n_states, dom.n_rings, dom.n_sectors) == (N, K, 4, 6)
    for name in ("r_inner_km", "r_outer_km", "theta_start_rad", "theta_end_rad"):
        np.testing.assert_array_equal(np.frombuffer(getattr(dom, name), "<f8"), getattr(run, name))
    np.testing.assert_array_equal(np.frombuffer(dom.prior, "<f8").reshape(N, K), run.prior)
    (_, cfg), = by_topic["/ssa/config"]
    assert (cfg.step_s, cfg.n_steps, cfg.keyframe_every, cfg.epoch_ns) == (10.0, 25, 10, run.epoch_ns)
    for got, want in zip(cfg.sensors, run.sensors, strict=True):
        assert (got.id, got.kind, got.name, got.max_range_km, got.max_half_angle_rad, got.policy) == (
            want.id, want.kind, want.name, want.max_range_km, want.max_half_angle_rad, want.policy)
        np.testing.assert_array_equal(np.frombuffer(got.likelihood, "<f8").reshape(K, K), want.likelihood)
    for got, want in zip(cfg.objects, run.objects, strict=True):
        assert (got.id, got.label, got.a_km, got.e, got.omega_rad, got.mean_anomaly_rad) == (
            want.id, want.label, want.a_km, want.e, want.omega_rad, want.mean_anomaly_rad)

    for k, (rec, _maps) in enumerate(steps):
        want_time = run.epoch_ns + k * 10_000_000_000
        lt, tr = by_topic["/ssa/truth"][k]
        assert lt == want_time and tr.t_s == rec.t_s and tr.earth_angle_rad == rec.earth_angle_rad
        assert tr.shared_cells == rec.metrics.shared_cells
        got = np.array([[o.id, o.label, o.cell] for o in tr.objects])
        np.testing.assert_array_equal(got, np.stack([rec.object_ids, rec.object_labels, rec.object_cells], 1))
        np.testing.assert_array_equal([[o.x_km, o.y_km] for o in tr.objects], rec.object_r)
        np.testing.assert_array_equal([[o.vx_km_s, o.vy_km_s] for o in tr.objects], rec.object_v)

        lt, sen = by_topic["/ssa/sensors"][k]
        assert lt == want_time
        for s, (got, want) in enumerate(zip(sen.sensors, rec.sensors, strict=True)):
            assert got.id == run.sensors[s].id and got.kind == run.sensors[s].kind
            assert [got.x_km, got.y_km, got.vx_km_s, got.vy_km_s] == [*rec.sensor_r[s], *rec.sensor_v[s]]
            np.testing.assert_array_equal(array(got, "field_of_regard"), want.field_of_regard)
            np.testing.assert_array_equal(array(got, "observed"), want.observed)
            np.testing.assert_array_equal(array(got, "values"), want.values)

        _, ln = by_topic["/ssa/links"][k]
        np.testing.assert_array_equal(np.stack([array(ln, "a"), array(ln, "b")], 1), rec.links)

        _, bel = by_topic["/ssa/belief"][k]
        assert bel.keyframe == (k % 10 == 0) and bel.n_states == K
        for got, want in zip(bel.sensors, rec.sensors, strict=True):
            np.testing.assert_array_equal(array(got, "changed_cells"), want.changed_cells)
            np.testing.assert_array_equal(array(got, "changed_probabilities").reshape(-1, K), want.changed_probs)

        _, dec = by_topic["/ssa/decisions"][k]
        for got, want in zip(dec.sensors, rec.sensors, strict=True):
            np.testing.assert_array_equal(array(got, "cells"), want.decided_cells)
            np.testing.assert_array_equal(array(got, "decisions"), want.decisions)

        _, met = by_topic["/ssa/metrics"][k]
        m = rec.metrics
        assert met.step == k and met.shared_cells == m.shared_cells
        got = np.array([[x.J, x.c_obs, x.n_obs_step, x.n_obs_total, x.n_fused_step, x.n_decided, x.missed,
                         x.false_detections, x.misclassified] for x in met.sensors])
        want = np.stack([m.J, m.c_obs, m.n_obs_step, m.n_obs_total, m.n_fused_step, m.n_decided, m.missed, m.false,
                         m.misclassified], 1)
        np.testing.assert_array_equal(got, want)
        assert [x.id for x in met.sensors] == [s.id for s in run.sensors]

    for kf in by_topic["/ssa/belief_keyframe"]:
        lt, msg = kf
        maps = steps[msg.step][1]
        assert lt == run.epoch_ns + msg.step * 10_000_000_000
        for s, got in enumerate(msg.sensors):
            np.testing.assert_array_equal(array(got, "probabilities").reshape(N, K), maps[s])


def test_decodes_in_a_process_without_ssa_sim(tmp_path, run):
    """The embedded schemas suffice: a fresh interpreter that never imports ssa decodes all."""
    path = record_run(tmp_path / "r.mcap", run, make_steps(run, n_steps=3))
    code = textwrap.dedent(f"""
        import sys
        sys.path = [p for p in sys.path if p not in ('', {str(HERE.parent)!r})]
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory
        with open({str(path)!r}, "rb") as fh:
            msgs = list(make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
        truth = [d for s, c, m, d in msgs if c.topic == "/ssa/truth"]
        assert [t.step for t in truth] == [0, 1, 2], truth
        assert truth[2].objects[0].id == 100
        assert not any(m == "ssa" or m.startswith(("ssa.", "orbits", "sensors")) for m in sys.modules)
        print(len(msgs))
    """)
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60,
                         env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) == 2 + 3 * 6 + 1 + 1  # static, 3 steps x 6 topics, 1 keyframe, summary


def test_summary_topic_and_result_metadata(tmp_path, run):
    outcomes = [ObjectOutcome(id=100, label=1, first_view_s=20.0, first_correct_s=60.0, first_correct_sensor=11),
                ObjectOutcome(id=101, label=2, first_view_s=None, first_correct_s=None, first_correct_sensor=None)]
    summary = {"steps": 5, "sensors": {"10": {"J_final": 0.25}}}
    rec = Recorder(tmp_path / "r.mcap", run, flush_seconds=None)
    for r, _ in make_steps(run, n_steps=5):
        rec.write_step(r)
    assert rec.close(outcomes=outcomes, summary=summary) == tmp_path / "r.mcap"
    (topic, _, lt, msg), = [x for x in plain_messages(tmp_path / "r.mcap") if x[0] == "/ssa/summary"]
    assert lt == run.epoch_ns + 40 * 10**9
    assert (msg.status, msg.steps_written, msg.last_step, msg.t_end_s) == ("completed", 5, 4, 40.0)
    a, b = msg.objects
    assert (a.id, a.label, a.first_view_s, a.first_correct_s, a.first_correct_sensor) == (100, 1, 20.0, 60.0, 11)
    assert b.id == 101 and not any(b.HasField(f) for f in ("first_view_s", "first_correct_s", "first_correct_sensor"))
    assert json.loads(msg.summary_json) == summary
    meta = read_metadata(tmp_path / "r.mcap")[RESULT_METADATA_NAME]
    assert json.loads(meta["summary"]) == summary
    assert (meta["status"], meta["steps_written"], meta["last_step"]) == ("completed", "5", "4")


# --------------------------------------------------------------------------------
# belief maps
# --------------------------------------------------------------------------------

def test_rebuilt_maps_equal_the_given_maps_exactly(tmp_path, run):
    steps = list(make_steps(run))
    path = record_run(tmp_path / "r.mcap", run, steps)
    for k in (0, 1, 9, 10, 11, 19, 20, 24):
        for s, sensor in enumerate(run.sensors):
            got = rebuild_belief(path, sensor.id, k)
            assert got.dtype == np.float64
            np.testing.assert_array_equal(got, steps[k][1][s])


@settings(max_examples=15, deadline=None)
@given(keyframe_every=st.integers(1, 7), n_steps=st.integers(1, 16), K=st.sampled_from([2, 3]),
       seed=st.integers(0, 2**16), data=st.data())
def test_rebuild_property(tmp_path_factory, keyframe_every, n_steps, K, seed, data):
    run = make_run(n_rings=2, n_sectors=3, S=2, No=1, K=K, n_steps=n_steps, keyframe_every=keyframe_every, seed=seed)
    steps = list(make_steps(run, seed=seed))
    path = record_run(tmp_path_factory.mktemp("p") / "r.mcap", run, steps, flush_seconds=0)
    k = data.draw(st.integers(0, n_steps - 1))
    s = data.draw(st.integers(0, 1))
    np.testing.assert_array_equal(rebuild_belief(path, run.sensors[s].id, k), steps[k][1][s])


def test_extra_keyframes_and_rebuild_errors(tmp_path, run):
    steps = list(make_steps(run, n_steps=4, always_beliefs=True))
    path = record_run(tmp_path / "r.mcap", run, steps)
    assert [m.step for _, _, m in read_messages(path, ["/ssa/belief_keyframe"])] == [0, 1, 2, 3]
    assert all(m.keyframe for _, _, m in read_messages(path, ["/ssa/belief"]))
    np.testing.assert_array_equal(rebuild_belief(path, 12, 3), steps[3][1][2])
    with pytest.raises(ValueError, match="sensor_id"):
        rebuild_belief(path, 99, 1)
    with pytest.raises(ValueError, match="step: 7"):
        rebuild_belief(path, 10, 7)


# --------------------------------------------------------------------------------
# determinism
# --------------------------------------------------------------------------------

@pytest.mark.parametrize("flush_seconds", [None, 0])
def test_same_inputs_give_identical_files(tmp_path, run, flush_seconds):
    a = record_run(tmp_path / "a.mcap", run, make_steps(run), flush_seconds=flush_seconds)
    b = record_run(tmp_path / "b.mcap", make_run(), make_steps(make_run()), flush_seconds=flush_seconds)
    assert a.read_bytes() == b.read_bytes()


def test_payloads_do_not_depend_on_chunking(tmp_path, run):
    a = record_run(tmp_path / "a.mcap", run, make_steps(run), flush_seconds=None)
    b = record_run(tmp_path / "b.mcap", run, make_steps(run), flush_seconds=0, compression="lz4", chunk_size=4096)
    c = record_run(tmp_path / "c.mcap", run, make_steps(run), compression="none")

    def payloads(p):
        with open(p, "rb") as fh:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]

    assert payloads(a) == payloads(b) == payloads(c)
    assert a.read_bytes() != b.read_bytes()  # chunk boundaries and compression differ, not the messages


# --------------------------------------------------------------------------------
# file life: temporary name, rename, abort, interruption, crash
# --------------------------------------------------------------------------------

def test_written_under_partial_name_then_renamed(tmp_path, run):
    path = tmp_path / "r.mcap"
    rec = Recorder(path, run)
    assert rec.partial_path == partial_path(path) and rec.partial_path.parent == tmp_path
    assert rec.partial_path.name.startswith(".r.mcap.") and rec.partial_path.name.endswith(".partial")
    for r, _ in make_steps(run, n_steps=3):
        rec.write_step(r)
        assert not path.exists() and rec.partial_path.exists()
    with pytest.raises(ValueError, match="another recording"):
        Recorder(path, run)
    assert rec.partial_path.exists()  # the refused second recorder left the first one alone
    rec.close()
    assert path.exists() and not rec.partial_path.exists()
    assert sorted(os.listdir(tmp_path)) == ["r.mcap"]
    rec.close()  # second close: nothing happens


def test_a_stale_partial_of_this_process_id_is_replaced(tmp_path, run):
    """A killed run whose process id comes back leaves a partial file: it no longer blocks."""
    path = tmp_path / "r.mcap"
    partial_path(path).write_bytes(b"left by a killed process")
    with Recorder(path, run) as rec:
        rec.write_step(next(make_steps(run))[0])
    assert sorted(os.listdir(tmp_path)) == ["r.mcap"]
    with pytest.raises(RuntimeError, match="closed"):
        rec.write_step(next(make_steps(run))[0])


def test_close_replaces_an_existing_file(tmp_path, run):
    path = tmp_path / "r.mcap"
    path.write_bytes(b"old")
    record_run(path, run, make_steps(run, n_steps=2))
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_abort_leaves_nothing(tmp_path, run):
    rec = Recorder(tmp_path / "r.mcap", run)
    rec.write_step(next(make_steps(run))[0])
    rec.abort()
    assert os.listdir(tmp_path) == []
    rec.abort()


def test_interrupted_close_keeps_a_finished_indexed_file(tmp_path, run):
    path = tmp_path / "r.mcap"
    rec = Recorder(path, run)
    for r, _ in make_steps(run, n_steps=7):
        rec.write_step(r)
    rec.close(interrupted=True)
    assert sorted(os.listdir(tmp_path)) == ["r.mcap"]
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        assert reader.get_summary().chunk_indexes
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert meta[RESULT_METADATA_NAME]["status"] == "interrupted"
    assert meta[RESULT_METADATA_NAME]["steps_written"] == "7"
    (_, _, summary), = read_messages(path, ["/ssa/summary"])
    assert summary.status == "interrupted" and summary.steps_written == 7


def test_context_manager_on_errors(tmp_path, run):
    with pytest.raises(ZeroDivisionError):
        with Recorder(tmp_path / "a.mcap", run):
            1 / 0
    assert os.listdir(tmp_path) == []  # nothing useful was written: removed
    (tmp_path / "b.mcap").write_bytes(b"an earlier recording")
    with pytest.raises(ZeroDivisionError):
        with Recorder(tmp_path / "b.mcap", run) as rec:
            for r, _ in make_steps(run, n_steps=2):
                rec.write_step(r)
            1 / 0
    # a failed run keeps nothing: the earlier file is untouched, no partial file is left
    assert (tmp_path / "b.mcap").read_bytes() == b"an earlier recording"
    assert sorted(os.listdir(tmp_path)) == ["b.mcap"]
    with pytest.raises(KeyboardInterrupt):
        with Recorder(tmp_path / "c.mcap", run) as rec:
            rec.write_step(next(make_steps(run))[0])
            raise KeyboardInterrupt
    assert read_metadata(tmp_path / "c.mcap")[RESULT_METADATA_NAME]["status"] == "interrupted"


_CHILD = """
import sys, time
sys.path.insert(0, {repo!r})
from tests.io.test_recording import make_run, make_steps
from ssa.io.writer import Recorder
run = make_run(n_steps=100000, keyframe_every=5)
rec = Recorder({path!r}, run, flush_seconds={flush!r})
print(rec.partial_path, flush=True)
for rec_step, _ in make_steps(run, n_steps=100000):
    rec.write_step(rec_step)
    print(rec.steps_flushed, flush=True)
    if rec.steps_flushed == {block_at!r}:
        sys.stdin.read()  # wait here to be killed
"""


def _spawn(tmp_path, flush, block_at):
    code = _CHILD.format(repo=str(HERE.parent), path=str(tmp_path / "run.mcap"), flush=flush, block_at=block_at)
    return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)


def test_killed_run_is_readable_up_to_the_last_flush_with_the_plain_reader(tmp_path):
    child = _spawn(tmp_path, flush=0, block_at=12)
    try:
        partial = Path(child.stdout.readline().strip())
        while int(child.stdout.readline()) < 12:
            pass
        child.kill()
    finally:
        child.communicate(timeout=30)  # reaps the child and closes its pipes
    assert not (tmp_path / "run.mcap").exists() and partial.exists()
    decoded = []
    with open(partial, "rb") as fh:
        reader = NonSeekingReader(fh, decoder_factories=[DecoderFactory()])  # plain streaming reader
        with pytest.raises(EndOfFile):  # no footer: the file just stops after the last flush
            for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
                decoded.append((channel.topic, msg))
    assert [m.step for t, m in decoded if t == "/ssa/truth"] == list(range(12))
    assert [m.step for t, m in decoded if t == "/ssa/belief_keyframe"] == [0, 5, 10]
    # the helpers read it too, and the maps rebuild exactly
    assert [m.step for _, _, m in read_messages(partial, ["/ssa/metrics"])] == list(range(12))
    assert read_metadata(partial)[METADATA_NAME]["scenario"] == SCENARIO_TEXT
    run = make_run(n_steps=100000, keyframe_every=5)
    maps = [m for _, m in make_steps(run, n_steps=12)]
    np.testing.assert_array_equal(rebuild_belief(partial, 11, 11), maps[11][1])


def test_run_killed_while_writing_keeps_every_flushed_step(tmp_path):
    """SIGKILL at an arbitrary moment, possibly inside a write: flushed steps survive."""
    child = _spawn(tmp_path, flush=0.02, block_at=-1)
    try:
        partial = Path(child.stdout.readline().strip())
        flushed = 0
        while flushed < 150:
            flushed = int(child.stdout.readline())
        child.kill()
    finally:
        child.communicate(timeout=30)  # reaps the child and closes its pipes
    steps = [m.step for _, _, m in read_messages(partial, ["/ssa/truth"])]
    assert len(steps) >= flushed and steps == list(range(len(steps)))


# --------------------------------------------------------------------------------
# bad parameters
# --------------------------------------------------------------------------------

def test_bad_parameters_raise_value_error_naming_them(tmp_path, run):
    p = tmp_path / "r.mcap"
    for kw, match in [({"flush_seconds": -1}, "flush_seconds"), ({"compression": "gzip"}, "compression"),
                      ({"chunk_size": 0}, "chunk_size")]:
        with pytest.raises(ValueError, match=match):
            Recorder(p, run, **kw)
    with pytest.raises(ValueError, match="directory"):
        Recorder(tmp_path / "missing" / "r.mcap", run)
    bad = [("prior", {"prior": np.ones((3, 3)) / 3}), ("n_states", {"n_states": 4}),
           ("keyframe_every", {"keyframe_every": 0}), ("metadata", {"metadata": {"seed": 3}}),
           ("r_outer_km", {"r_outer_km": np.ones(5)})]
    from dataclasses import replace
    for match, change in bad:
        with pytest.raises(ValueError, match=match):
            Recorder(p, replace(run, **change))
    assert os.listdir(tmp_path) == []


def test_malformed_step_writes_nothing(tmp_path, run):
    from dataclasses import replace
    path = tmp_path / "r.mcap"
    steps = [r for r, _ in make_steps(run, n_steps=3)]
    rec = Recorder(path, run)
    with pytest.raises(ValueError, match="rec.beliefs"):
        rec.write_step(replace(steps[0], beliefs=None))  # step 0 is a keyframe step
    rec.write_step(steps[0])
    bad_sensor = replace(steps[1].sensors[0], values=np.zeros(len(steps[1].sensors[0].observed) + 1))
    for match, r in [("rec.step", steps[0]),
                     ("values", replace(steps[1], sensors=[bad_sensor, *steps[1].sensors[1:]])),
                     ("rec.sensor_ids", replace(steps[1], sensor_ids=steps[1].sensor_ids[::-1])),
                     ("rec.links", replace(steps[1], links=np.zeros(3, dtype=int))),
                     ("rec.t_s", replace(steps[1], t_s=float("nan"))),
                     ("rec.metrics.J", replace(steps[1], metrics=replace(steps[1].metrics, J=np.zeros(2))))]:
        with pytest.raises(ValueError, match=match):
            rec.write_step(r)
    rec.write_step(steps[1])
    rec.close()
    assert [m.step for _, _, m in read_messages(path, ["/ssa/truth"])] == [0, 1]


# --------------------------------------------------------------------------------
# schemas and documentation
# --------------------------------------------------------------------------------

def test_docs_hold_the_schema_and_every_topic():
    doc = (HERE.parent / "docs" / "recording.md").read_text()
    assert proto_text() in doc, "docs/recording.md: the ```proto block is out of date; paste ssa.io.schemas.proto_text()"
    from ssa.io.schemas import TRACKING_SPEC
    assert proto_text(TRACKING_SPEC) in doc, \
        "docs/recording.md: the tracking ```proto block is out of date; paste proto_text(TRACKING_SPEC)"
    for topic, msg in TOPICS.items():
        assert f"`{topic}`" in doc and msg in SPEC


def test_grid_shape_is_derived_only_for_ring_sector_grids(tmp_path):
    from dataclasses import replace
    run = make_run(n_rings=3, n_sectors=5)
    path = record_run(tmp_path / "a.mcap", run, [])
    (_, _, dom), = read_messages(path, ["/ssa/domain"])
    assert (dom.n_rings, dom.n_sectors) == (3, 5)
    perm = np.random.default_rng(0).permutation(15)
    shuffled = replace(run, r_inner_km=run.r_inner_km[perm], r_outer_km=run.r_outer_km[perm],
                       theta_start_rad=run.theta_start_rad[perm], theta_end_rad=run.theta_end_rad[perm])
    path = record_run(tmp_path / "b.mcap", shuffled, [])
    (_, _, dom), = read_messages(path, ["/ssa/domain"])
    assert (dom.n_rings, dom.n_sectors) == (0, 0)
    one_ring = make_run(n_rings=1, n_sectors=4)
    path = record_run(tmp_path / "c.mcap", one_ring, [])
    (_, _, dom), = read_messages(path, ["/ssa/domain"])
    assert (dom.n_rings, dom.n_sectors) == (1, 4)


def test_read_messages_rejects_non_mcap(tmp_path):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"not an mcap file")
    with pytest.raises(ValueError, match="not an MCAP"):
        list(read_messages(p))


def test_any_truncation_reads_as_a_prefix(tmp_path, run):
    """Cut a file at many byte offsets (as a crash mid-write would): the helpers read a prefix."""
    path = record_run(tmp_path / "r.mcap", run, make_steps(run, n_steps=6), flush_seconds=0)
    data = path.read_bytes()
    full = [(t, lt, m.SerializeToString()) for t, lt, m in read_messages(path)]
    cut = tmp_path / "cut.mcap"
    lengths = set()
    for offset in np.unique(np.linspace(8, len(data) - 1, 250).astype(int)):
        cut.write_bytes(data[:offset])
        got = [(t, lt, m.SerializeToString()) for t, lt, m in read_messages(cut)]
        assert got == full[:len(got)]
        lengths.add(len(got))
    assert len(lengths) > 6 and max(lengths) == len(full)  # a cut in the summary section loses no message


def test_docs_examples_run(tmp_path, run, monkeypatch):
    """The reading and rebuilding examples of docs/recording.md run and give the right answers
    (the tracking-topics example before them is run by tests/sim/test_tracking.py)."""
    import re
    doc = (HERE.parent / "docs" / "recording.md").read_text()
    *_, read_example, rebuild_example = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    steps = list(make_steps(run))
    record_run(tmp_path / "run.mcap", run, steps)
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(read_example, "recording.md:read", "exec"), ns)
    assert ns["scenario"] == SCENARIO_TEXT
    np.testing.assert_array_equal(ns["xy"], steps[-1][0].object_r)
    exec(compile(rebuild_example, "recording.md:rebuild", "exec"), ns)
    for k in (3, 10, 24):
        np.testing.assert_array_equal(ns["belief_after"]("run.mcap", 11, k), steps[k][1][1])
