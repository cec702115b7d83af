"""The four recording readers (replay, export-foxglove, report, plot) on damaged and edge-case files.

Each must end with exit 0 or 2 and a one-line ``ssa-sim: error:`` message, never a
traceback: hand-made damage (absurd declared lengths, flipped bits in a chunk, a foreign
JSON ``/ssa/truth``, undecodable payloads), recordings without a complete step or without
sensors, and many random mutations of a small recording (``tests/mutants.py``).
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from mcap.opcode import Opcode

from tests.mutants import assert_clean_exit, mutation_tests, reader_commands, run_cli


def _records(data: bytes):
    """(opcode, offset) of the top-level records after the magic, up to the footer."""
    pos = 8
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        yield op, pos
        if op == Opcode.FOOTER or pos + 9 + length > len(data):
            return
        pos += 9 + length


def _first_chunk(data: bytes) -> int:
    return next(pos for op, pos in _records(data) if op == Opcode.CHUNK)


def _all_readers(path: Path, tmp: Path) -> dict[str, tuple[int, str]]:
    out = {}
    for argv in reader_commands(path, tmp):
        code, _out, err = run_cli(argv)
        assert_clean_exit(code, err, argv)
        out[argv[0] if argv[0] not in out else argv[0] + " " + argv[2]] = (code, err)
    return out


def _rewrite(src: Path, dst: Path, payload=None, foreign_truth: bool = False) -> None:
    """Copy recording ``src`` record by record; ``payload(topic, data)`` may replace message data;
    ``foreign_truth``: /ssa/truth becomes a JSON channel (another program's topic of that name)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        w = Writer(fout)
        w.start(profile="", library="test")
        schemas, channels = {}, {}
        for name, values in ((m.name, dict(m.metadata)) for m in reader.iter_metadata()):
            w.add_metadata(name, values)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in channels:
                if foreign_truth and channel.topic == "/ssa/truth":
                    sid = w.register_schema("Truth", "jsonschema", b'{"type": "object"}')
                    channels[channel.id] = w.register_channel(channel.topic, "json", sid)
                else:
                    if schema.id not in schemas:
                        schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                    channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                              schemas[schema.id])
            data = message.data
            if foreign_truth and channel.topic == "/ssa/truth":
                data = b'{"step": "not a number", "objects": [1, 2]}'
            elif payload is not None:
                data = payload(channel.topic, data)
            w.add_message(channels[channel.id], message.log_time, data, message.publish_time, message.sequence)
        w.finish()


@pytest.mark.parametrize("length", [1 << 63, (1 << 64) - 1, 1 << 40])
def test_absurd_declared_lengths_are_input_errors(tiny_recording, tmp_path, length):
    data = bytearray(tiny_recording.read_bytes())
    pos = _first_chunk(data)
    struct.pack_into("<Q", data, pos + 1, length)
    path = tmp_path / "long.mcap"
    path.write_bytes(bytes(data))
    got = _all_readers(path, tmp_path)
    assert got["export-foxglove"][0] == 2 and "input:" in got["export-foxglove"][1]


def test_flipped_bits_in_a_chunk_are_input_errors(tiny_recording, tmp_path):
    data = bytearray(tiny_recording.read_bytes())
    pos = _first_chunk(data)
    length = struct.unpack_from("<Q", data, pos + 1)[0]
    for k in range(8):
        data[pos + 9 + length // 2 + k] ^= 0xA5  # inside the compressed records
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    got = _all_readers(path, tmp_path)
    assert {k: v[0] for k, v in got.items()} == dict.fromkeys(got, 2), got
    assert "damaged" in got["export-foxglove"][1]


def test_a_foreign_json_truth_topic_is_refused(tiny_recording, tmp_path):
    path = tmp_path / "json_truth.mcap"
    _rewrite(tiny_recording, path, foreign_truth=True)
    got = _all_readers(path, tmp_path)
    assert {k: v[0] for k, v in got.items()} == dict.fromkeys(got, 2), got
    assert "channel /ssa/truth has schema 'Truth'" in got["export-foxglove"][1]


@pytest.mark.parametrize("topic", ["/ssa/truth", "/ssa/sensors", "/ssa/links"])
def test_garbage_payloads_are_input_errors(tiny_recording, tmp_path, topic):
    path = tmp_path / "garbage.mcap"
    _rewrite(tiny_recording, path, payload=lambda t, d: b"\xff\xff\xff\xff" if t == topic else d)
    code, _out, err = run_cli(["export-foxglove", str(path), str(tmp_path / "fox.mcap")])
    assert_clean_exit(code, err, topic)
    assert code == 2 and "input:" in err and f"a {topic} message does not decode" in err
    assert not (tmp_path / "fox.mcap").exists()
    _all_readers(path, tmp_path)


def test_export_refuses_what_replay_rejects(tiny_recording, tmp_path):
    """A damaged final metrics message: replay's summary rejects the file, so the export does too."""
    data = {"n": 0}

    def last_metrics(topic, d):
        if topic == "/ssa/metrics":
            data["n"] += 1
            if data["n"] == 16:
                return b"\x0a\x05garbage"
        return d

    path = tmp_path / "bad_metrics.mcap"
    _rewrite(tiny_recording, path, payload=last_metrics)
    replay = run_cli(["replay", str(path)])
    export = run_cli(["export-foxglove", str(path), str(tmp_path / "fox.mcap")])
    assert replay[0] == 2 and export[0] == 2, (replay, export)
    assert "damaged recording" in export[2] and export[2].startswith("ssa-sim: error: input: ")


@pytest.mark.parametrize("n_chunks", [1, 2, 3, 8])
def test_files_cut_after_a_chunk(tiny_recording, tmp_path, n_chunks):
    """A killed run: the first chunks, then nothing (before the configuration, before the first complete
    step, after a few steps). Where replay reads the file, the report does too (tables without figures
    when no step is complete)."""
    data = tiny_recording.read_bytes()
    chunks = [pos for op, pos in _records(data) if op == Opcode.CHUNK]
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:chunks[n_chunks]])
    got = _all_readers(path, tmp_path)
    assert "truncated" in got["replay"][1]
    if got["replay"][0] == 0:
        assert got["report"][0] == 0, got["report"]
    if got["export-foxglove"][0] == 0:  # run with -q: the warning is still shown
        assert "ssa-sim: warning: " in got["export-foxglove"][1] and "truncated" in got["export-foxglove"][1], got


def test_report_of_a_recording_without_a_complete_step(tmp_path):
    """Domain and config written, the run killed before its first step: a report with the tables only."""
    from ssa.replay import open_recording
    from ssa.viz.report import render_html
    from tests.io.test_recording import make_run, make_steps, record_run

    run = make_run(n_steps=3)
    path = record_run(tmp_path / "empty.mcap", run, make_steps(run, n_steps=0))
    with open_recording(path) as rec:
        assert rec.n_steps == 0
        html = render_html(rec, dpi=20)
    assert "No complete step is recorded: no figure." in html
    assert "<td>-</td>" in html or ">-<" in html
    code, _out, err = run_cli(["report", str(path), "-o", str(tmp_path / "rep"), "-q"])
    assert code == 0 and err == ""


def test_a_recording_without_sensors(tmp_path):
    from tests.io.test_recording import make_run, make_steps, record_run

    run = make_run(S=0, n_steps=4)
    path = record_run(tmp_path / "nosensors.mcap", run, make_steps(run))
    code, out, err = run_cli(["plot", str(path), "--figure", "map", "-o", str(tmp_path / "map.png")])
    assert code == 2 and "no sensors" in err, err
    assert_clean_exit(code, err, "plot map")
    got = _all_readers(path, tmp_path)
    assert got["replay"][0] == 0 and got["report"][0] == 0 and got["export-foxglove"][0] == 0, got


(test_mutated_recordings_through_every_reader,
 test_mutated_recordings_through_every_reader_many) = mutation_tests(reader_commands, fast=20, many=300)
# 300 under -m slow (each run draws new mutants: no derandomize, so the runs add up; the
# decoder all four readers share takes 3,000 more in tests/cli/test_cli_replay.py). Nearly
# all of this fuzz's work is `report` drawing the figures of the mutants every reader
# accepts (1.35 s of a mutant's 1.64 s; skipping the mutants that decode to the original's
# records would save little: 9 of 124 accepted do). 1,200 were 1,470 of the slow suite's
# 3,230 CPU seconds and the clean-clone CI run took 35 min; 600 took 777 s of a 30 min run
