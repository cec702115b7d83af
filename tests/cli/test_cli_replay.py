"""``ssa-sim replay``: summary, cell series, CSV, and bad input (exit 2, a message, never a traceback)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from tests.mutants import mutation_tests, record_small as _record, run_cli as _run


@pytest.fixture(scope="module")
def recording(small_recording) -> Path:
    return small_recording


# -- output ----------------------------------------------------------------------------


def test_summary_lists_run_sensors_and_objects(recording):
    code, out, err = _run(["replay", str(recording)])
    assert code == 0 and err == ""
    assert "scenario:  small" in out and "seed 1" in out and "status:    completed" in out
    assert "121 of 121 planned (steps 0..120, 60 s each)" in out
    assert "48 (6 rings x 8 sectors), 3 states" in out
    assert "space-1" in out and "ground-2" in out and "observations" in out and "misclassified" in out
    lines = out.splitlines()
    objects = lines[lines.index("objects") + 3:]
    assert len(objects) == 7  # objects 1, 2 and the population of five
    assert objects[0].split()[:3] == ["1", "G", "GEO"]


def test_cell_series_table_and_csv(recording, tmp_path):
    out_csv = tmp_path / "cell.csv"
    code, out, err = _run(["replay", str(recording), "--cell", "20", "--sensor", "2", "--csv", str(out_csv)])
    assert code == 0 and err == ""
    assert "cell 20, sensor 2 (ground-2)" in out and "P(X=2)" in out and "H [nat]" in out
    with open(out_csv, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["step", "t [s]", "sensor_id", "cell", "P(X=0)", "P(X=1)", "P(X=2)", "H [nat]"]
    assert len(rows) == 1 + 121 and {r[2] for r in rows[1:]} == {"2"}
    code, out, _ = _run(["replay", str(recording), "--cell", "20", "--changes"])
    assert code == 0 and "every change" in out and "sensor 1" in out and "sensor 2" in out
    code, out, _ = _run(["replay", str(recording), "--cell", "20", "--every", "40"])
    assert code == 0 and "4 of 121 steps" in out  # steps 0, 40, 80, 120


def test_metrics_csv(recording, tmp_path):
    out_csv = tmp_path / "metrics.csv"
    code, out, err = _run(["replay", str(recording), "--metrics-csv", str(out_csv)])
    assert code == 0 and f"metrics: {out_csv}" in out
    with open(out_csv, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["step", "t [s]", "sensor_id", "J [1]"] and len(rows) == 1 + 121 * 2


def test_truncated_recording_warns_and_exits_0(tmp_path):
    path = tmp_path / "killed.mcap"
    rec = _record(path, flush_seconds=0, close=False)  # a "killed" run: the partial file, never closed
    rec._stream.close()
    code, out, err = _run(["replay", str(rec.partial_path)])
    assert code == 0
    assert err.startswith("ssa-sim: warning:") and "truncated recording" in err and "steps 0..120 readable" in err
    assert "status:    truncated" in out and "(recomputed from the recorded steps)" in out
    # a check passes only for a complete, undamaged file
    code, out, err = _run(["replay", str(rec.partial_path), "--check"])
    assert code == 2 and "truncated (the run was killed)" in err and "read without damage" not in out


# -- bad input ---------------------------------------------------------------------------


def _foreign(path: Path) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="another-program")
        sid = w.register_schema(name="geometry_msgs/Pose", encoding="ros2msg", data=b"float64 x")
        cid = w.register_channel(topic="/pose", message_encoding="cdr", schema_id=sid)
        w.add_message(channel_id=cid, log_time=10, data=b"\x00" * 12, publish_time=10)
        w.finish()


@pytest.mark.parametrize("case, extra, message", [
    ("missing", [], "no such file"),
    ("directory", [], "is a directory"),
    ("text", [], "not an MCAP file"),
    ("foreign", [], "an MCAP file, but not an ssa-sim recording"),
    ("cell", ["--cell", "48"], "error: --cell 48 is out of range: the recording has 48 cells (0..47)"),
    ("cell", ["--cell", "-3"], "error: --cell -3 is out of range"),
    ("sensor", ["--cell", "1", "--sensor", "7"], "error: --sensor 7 is not in the recording; its sensors are [1, 2]"),
    ("options", ["--csv", "x.csv"], "--csv: needs --cell C"),
    ("options", ["--cell", "1", "--every", "0"], "--every: 0; expected a step interval >= 1"),
    ("options", ["--cell", "1", "--csv", "/no/such/dir/x.csv"], "directory '/no/such/dir' does not exist"),
])
def test_bad_input_exits_2_with_a_message(recording, tmp_path, case, extra, message):
    target = {"missing": tmp_path / "missing.mcap", "directory": tmp_path, "text": tmp_path / "notes.mcap",
              "foreign": tmp_path / "ros.mcap"}.get(case, recording)
    (tmp_path / "notes.mcap").write_text("not a recording\n")
    _foreign(tmp_path / "ros.mcap")
    code, out, err = _run(["replay", str(target), *extra])
    assert code == 2
    assert err.startswith("ssa-sim: error: ") and message in err, err
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize("option", ["--metrics-csv", "--csv"])
@pytest.mark.parametrize("alias", ["same", "symlink", "hardlink"])
def test_never_writes_onto_the_recording_it_reads(recording, tmp_path, option, alias):
    src = tmp_path / "c.mcap"
    src.write_bytes(recording.read_bytes())
    before = src.read_bytes()
    target = {"same": src, "symlink": tmp_path / "link.csv", "hardlink": tmp_path / "hard.csv"}[alias]
    if alias == "symlink":
        target.symlink_to(src)
    elif alias == "hardlink":
        target.hardlink_to(src)
    extra = ["--cell", "1"] if option == "--csv" else []
    code, out, err = _run(["replay", str(src), *extra, option, str(target)])
    assert code == 2 and f"{option}: " in err and "is the input file" in err and out == "", err
    assert src.read_bytes() == before


def test_csv_and_metrics_csv_must_differ(recording, tmp_path):
    out_csv = tmp_path / "both.csv"
    code, out, err = _run(["replay", str(recording), "--cell", "1", "--csv", str(out_csv),
                           "--metrics-csv", str(out_csv)])
    assert code == 2 and "--metrics-csv" in err and not out_csv.exists()


def test_check_reads_the_whole_file(recording, tmp_path):
    code, out, _ = _run(["replay", str(recording), "--check"])
    assert code == 0 and "read without damage" in out and "status:    completed" in out
    data = bytearray(recording.read_bytes())
    data[len(data) // 2] ^= 0x10  # somewhere in the data section, away from what the summary reads
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    code, out, err = _run(["replay", str(bad), "--check"])
    assert code == 2 and "damaged recording while checking the file" in err and out == ""


def test_through_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "cli.main", "replay", str(tmp_path / "none.mcap")],
                          capture_output=True, text=True, cwd=Path(__file__).parents[2])
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr


# -- mutated recordings --------------------------------------------------------------------


def _replay_commands(path: Path, tmp: Path) -> list[list[str]]:
    return [["replay", str(path)], ["replay", str(path), "--check"],
            ["replay", str(path), "--cell", "9", "--metrics-csv", str(tmp / "m.csv")]]


(test_mutated_recordings_exit_0_or_2_without_a_traceback,
 test_mutated_recordings_exit_0_or_2_without_a_traceback_many) = mutation_tests(_replay_commands)


@pytest.mark.parametrize("option", ["--metrics-csv", "--csv"])
@pytest.mark.parametrize("name, message", [("m.txt", "expected a file name ending in .csv"),
                                           ("out/", "names a directory")])
def test_csv_outputs_are_csv_file_names(recording, tmp_path, monkeypatch, option, name, message):
    monkeypatch.chdir(tmp_path)
    extra = ["--cell", "1"] if option == "--csv" else []
    code, out, err = _run(["replay", str(recording), *extra, option, name])
    assert code == 2 and f"{option}: {name!r}" in err and message in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []
