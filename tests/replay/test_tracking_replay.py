"""ssa.replay.tracking against the raw tracking topics read with the plain mcap reader."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from scipy.stats import chi2

from ssa.errors import InputError
from ssa.replay import open_recording
from ssa.replay import tracking as trk

@pytest.fixture(scope="module")
def tracking_path(tracking_recording):
    return tracking_recording


@pytest.fixture(scope="module")
def rec(tracking_path):
    r = open_recording(tracking_path)
    yield r
    r.close()


@pytest.fixture(scope="module")
def raw(tracking_path):
    """The tracking topics and the truth, decoded by mcap_protobuf (not by the project's reader)."""
    out = defaultdict(list)
    with open(tracking_path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, ch, _m, msg in reader.iter_decoded_messages(
                topics=["/ssa/tracks", "/ssa/measurements", "/ssa/truth"], log_time_order=True):
            out[ch.topic].append(msg)
    return out


def _raw_tracks(raw):
    rows = defaultdict(list)
    for k, msg in enumerate(raw["/ssa/tracks"]):
        for s in msg.sensors:
            tid = np.frombuffer(s.track_ids, "<i4")
            rows["pos"].append(np.full(tid.size, k))
            rows["sensor"].append(np.full(tid.size, s.id))
            rows["tid"].append(tid)
            rows["oid"].append(np.frombuffer(s.object_ids, "<i4"))
            rows["status"].append(np.frombuffer(s.status, "u1"))
            rows["state"].append(np.frombuffer(s.state, "<f8").reshape(-1, 4))
            rows["cov"].append(np.frombuffer(s.covariance, "<f8").reshape(-1, 4, 4))
            rows["cell"].append(np.frombuffer(s.cells, "<i4"))
    return {k: np.concatenate(v) for k, v in rows.items()}


def _truth_state(raw, k: int, oid: int) -> np.ndarray:
    o = next(o for o in raw["/ssa/truth"][k].objects if o.id == oid)
    return np.array([o.x_km, o.y_km, o.vx_km_s, o.vy_km_s])


def test_the_recording_has_tracks_on_several_sensors(rec, raw):
    assert trk.has_tracking(rec)
    assert len(raw["/ssa/tracks"]) == len(raw["/ssa/truth"]) == rec.n_steps
    r = _raw_tracks(raw)
    assert np.sum(r["status"] == 1) > 100 and len(np.unique(r["sensor"])) >= 2


def test_tracking_data_holds_every_raw_track_row_and_look(rec, raw):
    d = trk.tracking_data(rec)
    r = _raw_tracks(raw)
    t = d.tracks
    assert len(t) == len(r["tid"])
    np.testing.assert_array_equal(t.pos, r["pos"])
    np.testing.assert_array_equal(t.sensor_ids, r["sensor"])
    np.testing.assert_array_equal(t.track_ids, r["tid"])
    np.testing.assert_array_equal(t.object_ids, r["oid"])
    np.testing.assert_array_equal(t.status, r["status"])
    np.testing.assert_array_equal(t.state, r["state"])
    np.testing.assert_array_equal(t.covariance, r["cov"])
    np.testing.assert_array_equal(t.cells, r["cell"])
    np.testing.assert_array_equal(d.steps, [m.step for m in raw["/ssa/tracks"]])
    np.testing.assert_array_equal(d.t_s, [m.t_s for m in raw["/ssa/tracks"]])
    np.testing.assert_array_equal(t.t_s, d.t_s[r["pos"]])
    for name, field in (("search_looks", "n_search_looks"), ("track_looks", "n_track_looks"),
                        ("associated", "n_associated")):
        want = np.array([[getattr(s, field) for s in m.sensors] for m in raw["/ssa/tracks"]])
        np.testing.assert_array_equal(getattr(d, name), want)
    custody = np.array([np.frombuffer(m.custody, "u1") for m in raw["/ssa/tracks"]]).astype(bool)
    np.testing.assert_array_equal(d.custody, custody)
    k = int(np.argmax(np.diff(d.tracks.pos, prepend=-1, append=len(d.t_s)) > 0))
    assert set(d.at(int(d.tracks.pos[k])).tolist()) == set(np.flatnonzero(t.pos == t.pos[k]).tolist())


def test_measurement_rows_match_the_raw_topic(rec, raw):
    m = trk.tracking_data(rec).measurements
    kinds, cells, oids, rng, brg, sr, sig = [], [], [], [], [], [], []
    for msg in raw["/ssa/measurements"]:
        for s in msg.sensors:
            kind = np.frombuffer(s.kind, "u1")
            kinds.append(kind)
            cells.append(np.frombuffer(s.cells, "<i4"))
            oids.append(np.frombuffer(s.object_ids, "<i4"))
            rng.append(np.frombuffer(s.range_km, "<f8"))
            brg.append(np.frombuffer(s.bearing_rad, "<f8"))
            sr.append(np.tile([s.x_km, s.y_km], (kind.size, 1)))
            sig.append(np.tile([s.range_sigma_km, s.bearing_sigma_rad], (kind.size, 1)))
    assert len(m) == sum(map(len, kinds)) > 0
    np.testing.assert_array_equal(m.kind, np.concatenate(kinds))
    np.testing.assert_array_equal(m.cells, np.concatenate(cells))
    np.testing.assert_array_equal(m.object_ids, np.concatenate(oids))
    np.testing.assert_array_equal(m.range_km, np.concatenate(rng))
    np.testing.assert_array_equal(m.bearing_rad, np.concatenate(brg))
    np.testing.assert_array_equal(m.sensor_r, np.concatenate(sr))
    np.testing.assert_array_equal(np.c_[m.range_sigma_km, m.bearing_sigma_rad], np.concatenate(sig))
    assert np.all(np.isnan(m.range_km[~np.isfinite(m.range_sigma_km)]))


def test_looks_are_the_per_sensor_counts(rec, raw):
    lk = trk.looks(rec)
    want = np.array([[(s.n_search_looks, s.n_track_looks) for s in m.sensors] for m in raw["/ssa/tracks"]])
    np.testing.assert_array_equal(lk.search, want[..., 0])
    np.testing.assert_array_equal(lk.track, want[..., 1])
    taken = np.array([[len(s.kind) for s in m.sensors] for m in raw["/ssa/measurements"]])
    np.testing.assert_array_equal(lk.measurements, taken)
    assert lk.track.sum() > 0 and lk.search.sum() > lk.track.sum()


def test_track_errors_by_hand(rec, raw):
    err = trk.track_errors(rec)
    r = _raw_tracks(raw)
    with_obj = np.flatnonzero(r["oid"] >= 0)
    assert err.has_object.sum() == with_obj.size
    assert np.all(np.isnan(err.error_km[r["oid"] < 0]))
    rng = np.random.default_rng(3)
    for i in rng.choice(with_obj, 12, replace=False).tolist():
        truth = _truth_state(raw, int(r["pos"][i]), int(r["oid"][i]))
        e = r["state"][i, :2] - truth[:2]
        np.testing.assert_allclose(err.error[i], e, rtol=0, atol=1e-9)
        assert err.error_km[i] == pytest.approx(np.hypot(*e), abs=1e-9)
        P = r["cov"][i]
        np.testing.assert_allclose(err.bound_xy[i], 3 * np.sqrt([P[0, 0], P[1, 1]]))
        assert err.bound_r[i] == pytest.approx(3 * np.sqrt(P[0, 0] + P[1, 1]))
    # confirmed tracks are mostly within their 3-sigma radial bound (custody rule, km-level errors)
    conf = err.has_object & (err.rows.status == 1)
    assert np.mean(err.error_km[conf] <= err.bound_r[conf]) > 0.5


def test_nees_by_hand_and_its_band(rec, raw):
    ne = trk.nees(rec)
    r = _raw_tracks(raw)
    rng = np.random.default_rng(5)
    for i in rng.choice(np.flatnonzero(r["oid"] >= 0), 10, replace=False).tolist():
        e = r["state"][i] - _truth_state(raw, int(r["pos"][i]), int(r["oid"][i]))
        assert ne.value[i] == pytest.approx(float(e @ np.linalg.inv(r["cov"][i]) @ e), rel=1e-8)
    assert np.all(np.isnan(ne.value[r["oid"] < 0]))
    busy = np.flatnonzero(ne.n_confirmed > 0)
    assert busy.size > len(ne.t_s) // 2
    for k in busy[:: max(1, busy.size // 5)].tolist():
        sel = (r["pos"] == k) & (r["status"] == 1) & (r["oid"] >= 0)
        assert ne.n_confirmed[k] == sel.sum()
        assert ne.mean_confirmed[k] == pytest.approx(np.mean(ne.value[sel]))
        n = int(sel.sum())
        np.testing.assert_allclose(ne.band[k], chi2.ppf([0.025, 0.975], 4 * n) / n)
    idle = ne.n_confirmed == 0
    assert np.all(np.isnan(ne.mean_confirmed[idle])) and np.all(np.isnan(ne.band[idle]))


@pytest.mark.parametrize("confidence", [1.5, 0.0, 1.0, float("nan"), True, "0.9", None])
def test_a_bad_nees_confidence_is_named_not_called_damage(rec, confidence):
    with pytest.raises(InputError, match=r"^confidence: .*expected a probability strictly between 0 and 1") as info:
        trk.nees(rec, confidence=confidence)
    assert "damaged" not in str(info.value)


def test_queries_on_a_closed_recording_say_it_is_closed(tracking_path):
    with open_recording(tracking_path) as r:
        pass
    for query in (r.metrics, r.summary, lambda: r.cell_series(0), lambda: trk.nees(r), lambda: trk.looks(r)):
        with pytest.raises(InputError, match="the recording is closed") as info:
            query()
        assert "damaged" not in str(info.value)


def test_custody_timeline_and_fraction_after_the_first_track(rec, raw):
    cu = trk.custody_timeline(rec)
    r = _raw_tracks(raw)
    ids = [o.id for o in raw["/ssa/truth"][0].objects]
    custody = np.array([np.frombuffer(m.custody, "u1") for m in raw["/ssa/tracks"]]).astype(bool)
    np.testing.assert_array_equal(cu.in_custody, custody)
    assert cu.in_custody.shape == (rec.n_steps, len(ids)) and cu.geo.any() and (~cu.geo).any()
    for j, oid in enumerate(ids):
        live = (r["oid"] == oid) & (r["status"] != 2)
        if not live.any():
            assert np.isnan(cu.fraction[j]) and np.isnan(cu.first_track_s[j])
            assert not custody[:, j].any()
            continue
        first = int(r["pos"][live].min())
        assert cu.first_track_s[j] == raw["/ssa/tracks"][first].t_s
        assert cu.fraction[j] == pytest.approx(custody[first:, j].mean())
        assert cu.tracked[first, j] and not cu.tracked[:first, j].any()
    assert np.nanmax(cu.fraction) == 1.0 and np.isnan(cu.fraction).any()


def test_a_recording_without_tracking_is_refused_by_name(tiny_recording):
    with open_recording(tiny_recording) as r:
        assert not trk.has_tracking(r) and trk.tracks_channel_id(r) is None
        for query in (trk.tracking_data, trk.track_errors, trk.nees, trk.custody_timeline, trk.looks):
            with pytest.raises(InputError, match="no tracking topics") as info:
                query(r)
            assert str(tiny_recording) in str(info.value) and "\n" not in str(info.value)


def test_message_tracks_reads_one_payload(rec, raw, tracking_path):
    cid = trk.tracks_channel_id(rec)
    assert rec.channels[cid].topic == "/ssa/tracks"
    with open(tracking_path, "rb") as fh:
        _s, _c, m = next(make_reader(fh).iter_messages(topics=["/ssa/tracks"]))
    step, per_sensor = trk.message_tracks(rec, m.data)
    assert step == raw["/ssa/tracks"][0].step
    assert [p[0] for p in per_sensor] == rec.sensor_ids.tolist()
    from ssa.replay import RecordingError

    with pytest.raises(RecordingError, match="does not decode"):
        trk.message_tracks(rec, b"\xff\xff\xff")


def test_a_tracks_payload_with_uneven_arrays_is_a_recording_error(rec):
    from ssa.io.schemas import MESSAGES
    from ssa.replay import RecordingError

    ok = MESSAGES["SensorTracks"](id=1, track_ids=np.array([7], "<i4").tobytes(), status=b"\x01",
                                  state=np.zeros(4).tobytes(), covariance=np.eye(4).tobytes())
    step, rows = trk.message_tracks(rec, MESSAGES["Tracks"](step=3, sensors=[ok]).SerializeToString())
    assert step == 3 and rows[0][1].tolist() == [7] and rows[0][4].shape == (1, 4, 4)
    bad = MESSAGES["SensorTracks"](id=1, track_ids=np.array([7, 8], "<i4").tobytes(), status=b"\x01\x01",
                                   state=np.zeros(4).tobytes(), covariance=np.eye(4).tobytes())
    with pytest.raises(RecordingError, match=r"step 3, sensor 1: state holds 32 bytes; expected 2 rows"):
        trk.message_tracks(rec, MESSAGES["Tracks"](step=3, sensors=[bad]).SerializeToString())


@pytest.mark.parametrize("budget", [None, 3])
def test_replay_summary_lines_give_the_run_summary_figures(tmp_path, budget):
    """The looks (with the budget), tracks and custody lines ``ssa-sim replay`` prints from the
    tracking topics and the recorded scenario equal those ``ssa-sim run`` printed from the
    loop's own totals."""
    from ssa.scenario import load_scenario, scenario_with
    from ssa.sim.build import build_world
    from ssa.sim.run import record_world
    from ssa.sim.summary import _tracking_lines, object_statuses

    over = {"tracking.enabled": True, "simulation.duration_s": 5400.0, "belief.transition": "keplerian-advection"}
    if budget is not None:
        over.update({"tracking.looks_per_step": budget, "tracking.allocation": "round-robin"})
    world, run = build_world(scenario_with(load_scenario("leo-meo-mix"), over))
    result = record_world(world, run, tmp_path / "t.mcap")
    geo = np.array([s.geo for s in object_statuses(world, result)], dtype=bool)
    want = [line for line in _tracking_lines(world, result, geo) if line]
    assert want[0].endswith("; budget unlimited" if budget is None else "; budget 3 per sensor per step (round-robin)")
    with open_recording(tmp_path / "t.mcap") as r:
        got = trk.summary_lines(r)
    assert got == want
    assert "objects ever tracked: " in got[1] and "mean custody after the first track: " in got[1]
    with open_recording(tmp_path / "t.mcap") as r:  # the off-GEO figure is the custody timeline's, off GEO
        cu = trk.custody_timeline(r)
    off = np.isfinite(cu.fraction) & ~cu.geo
    assert off.any() and f"(off GEO: {100 * np.mean(cu.fraction[off]):.0f}%)" in got[1]
    # the pooled median of the confirmed track-steps' errors, not a median of per-step RMSEs
    with open_recording(tmp_path / "t.mcap") as r:
        err = trk.track_errors(r)
    conf = (err.rows.status == 1) & err.has_object
    if budget is not None and not conf.any():  # no confirmed track in 1.5 h at 3 looks: no error to state
        assert "position error" not in got[1] and result.extra["tracking"]["error_median_km"] is None
        return
    assert f"position error, median over track-steps: {np.median(err.error_km[conf]):.2f} km" in got[1]
    assert result.extra["tracking"]["error_median_km"] == pytest.approx(np.median(err.error_km[conf]), rel=1e-12)


def test_cli_replay_prints_the_tracking_lines_only_with_tracks(tracking_path, small_recording):
    from tests.mutants import run_cli

    code, out, err = run_cli(["replay", str(tracking_path)])
    assert code == 0 and "tracks at the end: " in out and "looks: " in out, err
    code, out, err = run_cli(["replay", str(small_recording)])
    assert code == 0 and "tracks at the end: " not in out, err


def test_array_gives_track_states_and_covariances_in_rows(tracking_path):
    """``ssa.io.writer.array``: a track's state (T, 4) and covariance (T, 4, 4), the same numbers
    as numpy.frombuffer on the plain reader's bytes; other fields flat."""
    from ssa.io.schemas import MESSAGES
    from ssa.io.writer import array, read_messages

    seen = 0
    for _topic, _t, msg in read_messages(tracking_path, ["/ssa/tracks"]):
        for entry in msg.sensors:
            T = len(array(entry, "track_ids"))
            state, cov = array(entry, "state"), array(entry, "covariance")
            assert state.shape == (T, 4) and cov.shape == (T, 4, 4) and array(entry, "status").shape == (T,)
            np.testing.assert_array_equal(state.ravel(), np.frombuffer(entry.state, "<f8"))
            np.testing.assert_array_equal(cov.ravel(), np.frombuffer(entry.covariance, "<f8"))
            seen += T
    assert seen > 0
    bad = MESSAGES["SensorTracks"](state=np.zeros(6).tobytes())
    with pytest.raises(ValueError, match=r"SensorTracks.state: 6 values; expected a multiple of 4"):
        array(bad, "state")


@pytest.mark.parametrize("pos", [-1, 10**6, 1.0, True, "3"])
def test_tracking_data_at_names_a_position_outside_the_steps(rec, pos):
    data = trk.tracking_data(rec)
    with pytest.raises(InputError, match=rf"^pos: .*; expected a step position 0\.\.{len(data.steps) - 1}"):
        data.at(pos)
    assert len(data.at(len(data.steps) - 1)) == np.sum(data.tracks.pos == len(data.steps) - 1)
