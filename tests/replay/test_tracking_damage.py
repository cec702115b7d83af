"""Damaged tracking topics: every reader of them (replay, plot, export-foxglove) refuses the
same damage with one line, exit 2, no traceback and no output file.

Each case rewrites the tracking messages of one short recording with the plain mcap
reader and writer, the way a broken writer or a bad edit would leave them.
"""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from ssa.io.schemas import MESSAGES
from tests.mutants import run_cli


def _f8(ss, field, fn):
    setattr(ss, field, fn(np.frombuffer(getattr(ss, field), "<f8").copy()).tobytes())


def _i4(ss, field, value):
    setattr(ss, field, np.full(len(getattr(ss, field)) // 4, value, "<i4").tobytes())


def _u1(ss, field, value):
    setattr(ss, field, np.full(len(getattr(ss, field)), value, "u1").tobytes())


def _nan(a):
    a[:] = np.nan
    return a


def _neg(a):
    return -a


def _skew(a):
    """P[0, 1] of the first track up by 1 km^2, P[1, 0] left: no longer symmetric (a trial's edit)."""
    a[1] += 1.0
    return a


def _huge(a):
    a[:] = 1e300
    return a


#: name -> (what to do to a /ssa/tracks message m, to a /ssa/measurements message m (per
#: sensor entry ss where it applies), the words of the expected error)
CASES = {
    "nan state": (lambda m: [_f8(s, "state", _nan) for s in m.sensors if s.track_ids], None, "not finite"),
    "covariance not positive definite": (lambda m: [_f8(s, "covariance", _neg) for s in m.sensors if s.track_ids],
                                         None, "not positive definite"),
    "covariance not symmetric": (lambda m: [_f8(s, "covariance", _skew) for s in m.sensors if s.track_ids], None,
                                 "a covariance that is not symmetric"),
    "state beyond any orbit": (lambda m: [_f8(s, "state", _huge) for s in m.sensors if s.track_ids], None,
                               "a state that is not finite or beyond 1e+09"),
    "a track id twice": (lambda m: [_i4(s, "track_ids", 7) for s in m.sensors if len(s.track_ids) >= 8], None,
                         "a track id twice"),
    "unknown object": (lambda m: [_i4(s, "object_ids", 987654) for s in m.sensors if s.track_ids], None,
                       "object id the run does not have"),
    "status 9": (lambda m: [_u1(s, "status", 9) for s in m.sensors if s.status], None, "status above 2"),
    "wrong step": (lambda m: setattr(m, "step", m.step + 100000), None, "says step"),
    "sensors swapped": (lambda m: m.sensors[0].__setattr__("id", m.sensors[1].id), None, "lists sensors"),
    "measurement kind 9": (None, lambda m: [_u1(s, "kind", 9) for s in m.sensors if s.kind], "a kind other than"),
    "measurement bearing nan": (None, lambda m: [_f8(s, "bearing_rad", _nan) for s in m.sensors if s.kind],
                                "a bearing, or a measured range, that is not finite"),
    "measurement sensor position nan": (None, lambda m: [setattr(s, "x_km", float("nan")) for s in m.sensors],
                                        "sensor position that is not finite"),
    "measurements dropped": (None, "drop", "has no /ssa/measurements message"),
}


def _rewrite(src, dst, on_tracks, on_measurements):
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        w = Writer(fout)
        w.start(profile="", library="test rewrite")
        schemas = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {cid: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
                    for cid, c in summary.channels.items()}
        for md in reader.iter_metadata():
            w.add_metadata(md.name, dict(md.metadata))
        for _schema, ch, msg in reader.iter_messages(log_time_order=False):
            data = msg.data
            if ch.topic == "/ssa/tracks" and on_tracks is not None:
                m = MESSAGES["Tracks"].FromString(data)
                on_tracks(m)
                data = m.SerializeToString()
            elif ch.topic == "/ssa/measurements" and on_measurements is not None:
                if on_measurements == "drop":
                    continue
                m = MESSAGES["Measurements"].FromString(data)
                on_measurements(m)
                data = m.SerializeToString()
            w.add_message(channels[ch.id], msg.log_time, data, msg.publish_time, msg.sequence)
        w.finish()


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    p = tmp_path_factory.mktemp("damage") / "base.mcap"
    code, _out, err = run_cli(["run", "leo-meo-mix", "-q", "--duration", "3600", "--set", "tracking.enabled=true",
                               "-o", str(p)])
    assert code == 0, err
    return p


def test_the_undamaged_copy_reads(base, tmp_path):
    """The rewrite itself changes nothing a reader checks."""
    copy = tmp_path / "copy.mcap"
    _rewrite(base, copy, lambda m: None, lambda m: None)
    for argv in (["replay", str(copy)], ["plot", str(copy), "--figure", "nees", "-o", str(tmp_path / "n.png")],
                 ["export-foxglove", str(copy), str(tmp_path / "f.mcap")]):
        code, _out, err = run_cli(argv)
        assert code == 0, (argv, err)


@pytest.mark.parametrize("case", sorted(CASES))
def test_damaged_tracking_topics_are_refused_alike(base, tmp_path, case):
    on_tracks, on_measurements, words = CASES[case]
    bad = tmp_path / "bad.mcap"
    _rewrite(base, bad, on_tracks, on_measurements)
    outputs = {"plot": tmp_path / "n.png", "export-foxglove": tmp_path / "f.mcap"}
    for argv in (["replay", str(bad)], ["plot", str(bad), "--figure", "nees", "-o", str(outputs["plot"])],
                 ["plot", str(bad), "--figure", "custody", "-o", str(outputs["plot"])],
                 ["export-foxglove", str(bad), str(outputs["export-foxglove"])]):
        code, _out, err = run_cli(argv)
        assert code == 2, (argv, err)
        assert "Traceback" not in err and err.strip().count("\n") == 0, err
        assert "damaged recording" in err and words in err, err
        if case not in ("wrong step", "sensors swapped", "measurements dropped"):  # those name the step alone
            assert " at step " in err and ", sensor " in err and "(got " in err, err  # where, and the value
        assert not any(p.exists() for p in outputs.values()), argv


def test_a_tracked_file_cut_before_its_first_step_says_so(base, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(base.read_bytes()[:20000])
    for figure in ("nees", "custody", "tracks", "looks", "map"):
        code, _out, err = run_cli(["plot", str(cut), "--figure", figure, "-o", str(tmp_path / "c.png")])
        assert code == 2 and "the recording holds no complete step" in err and "Traceback" not in err, err
    code, out, err = run_cli(["replay", str(cut)])
    assert code == 0 and "no complete step is readable" in err and "KeyError" not in err + out
