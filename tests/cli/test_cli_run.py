"""``ssa-sim run`` as a user meets it: exit codes, messages, files written and left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tests.bad_scenarios import CASES
from cli.main import main

DATA = Path(__file__).resolve().parents[1] / "data"
SMALL = DATA / "scenario_small.toml"
REPO = Path(__file__).resolve().parents[2]


def _cli(*args, cwd, timeout=300, **kw):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "cli.main", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env, **kw)


def _status(path: Path) -> str:
    with open(path, "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    return meta["ssa-sim-result"]["status"]


def test_run_small_scenario_writes_one_finished_recording(tmp_path):
    out = tmp_path / "run.mcap"
    p = _cli("run", str(SMALL), "-o", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "sensors (final step)" in p.stdout and "objects" in p.stdout
    assert sorted(x.name for x in tmp_path.iterdir()) == ["run.mcap"]  # no partial file left
    assert _status(out) == "completed"


def test_default_run_is_the_sbss_paper_scenario_named_after_it(tmp_path):
    p = _cli("run", "--duration", "1800", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout == ""  # --quiet: no summary
    assert [x.name for x in tmp_path.iterdir()] == ["sbss-paper.mcap"]
    with open(tmp_path / "sbss-paper.mcap", "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta["ssa-sim"]["scenario_name"] == "sbss-paper"
    assert "ssa-sim run --duration 1800 --quiet" in meta["ssa-sim"]["command_line"]


@pytest.mark.parametrize("path,expected", CASES, ids=[c[0].stem for c in CASES])
def test_malformed_scenarios_exit_2_naming_the_field_and_leave_no_file(path, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out.mcap"
    rc = main(["run", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert expected in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args,expected", [
    (["--step", "-5"], "simulation.step_s"),
    (["--duration", "0"], "simulation.duration_s"),
    (["--step", "99999"], "simulation.step_s"),
    (["--seed", "-1"], "simulation.seed"),
    (["--builtin", "no-such"], "no-such"),
    (["-o", "missing-dir/x.mcap"], "--output"),
    (["-o", "x.txt"], "--output"),
    (["--step", "abc"], "--step"),
])
def test_bad_command_line_values_exit_2(args, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:  # argparse type errors exit from inside the parser
        raise SystemExit(main(["run", str(SMALL), *args] if "--builtin" not in args else ["run", *args]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_sigint_finishes_the_file_marks_it_interrupted_and_exits_130(tmp_path):
    out = tmp_path / "long.mcap"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "run", "--builtin", "sbss-paper", "--step", "1",
                             "-o", str(out), "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.name.endswith(".partial") for p in tmp_path.iterdir()):
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert [p.name for p in tmp_path.iterdir()] == ["long.mcap"]
    assert _status(out) == "interrupted"


def test_killed_run_leaves_a_partial_file_readable_up_to_the_last_flush(tmp_path):
    scenario = tmp_path / "quick-flush.toml"
    text = SMALL.read_text().replace("duration_s = 7200.0", "duration_s = 172800.0").replace(
        "step_s = 60.0", "step_s = 1.0").replace("keyframe_every = 50", "keyframe_every = 50\nflush_seconds = 0.2")
    scenario.write_text(text)
    out = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "run", str(scenario), "-o", str(out), "--quiet"],
                            cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    partial = None
    while time.time() < deadline:
        partials = [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]
        if partials and partials[0].stat().st_size > 50_000:
            partial = partials[0]
            break
        time.sleep(0.1)
    proc.kill()
    proc.wait(timeout=30)
    assert partial is not None and not out.exists()
    from ssa.io.writer import read_messages

    steps = [m.step for _, _, m in read_messages(partial, topics=["/ssa/truth"])]
    assert len(steps) > 10 and steps == list(range(len(steps)))  # a clean prefix of the run


@pytest.mark.parametrize("error", [MemoryError, RuntimeError])
def test_failed_run_leaves_an_existing_output_untouched_and_says_failed(error, tmp_path, capsys, monkeypatch):
    import ssa.sim.run

    out = tmp_path / "keep.mcap"
    out.write_bytes(b"the user's earlier recording")
    real = ssa.sim.run.simulate

    def failing(world, record=None, **kw):  # two steps written, then an error like a failed allocation
        calls = iter(range(3))
        real(world, record=record, should_stop=lambda: next(calls) >= 2)
        raise error("boom")

    monkeypatch.setattr(ssa.sim.run, "simulate", failing)
    argv = ["run", str(DATA / "scenario_small.toml"), "-q", "-o", str(out), "--overwrite"]
    if error is MemoryError:
        assert main(argv) == 1
    else:
        with pytest.raises(RuntimeError):
            main(argv)
    err = capsys.readouterr().err
    assert "run failed" in err and "untouched" in err
    assert out.read_bytes() == b"the user's earlier recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mcap"]


def test_default_output_is_named_after_the_scenario_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    variant = tmp_path / "my_variant.toml"
    variant.write_text(SMALL.read_text())
    assert main(["run", str(variant), "-q"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my_variant.mcap", "my_variant.toml"]


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


#: every command that writes a file, with the flag that names it; "OUT" is replaced by an existing file
WRITERS = [
    (["run", str(SMALL), "-q", "-o", "OUT.mcap"], "--output"),
    (["replay", "REC", "--metrics-csv", "OUT.csv"], "--metrics-csv"),
    (["replay", "REC", "--cell", "1", "--csv", "OUT.csv"], "--csv"),
    (["plot", "REC", "--figure", "metrics", "-o", "OUT.png"], "--output"),
    (["report", "REC", "-o", "OUTDIR"], "--output"),
    (["export-foxglove", "REC", "OUT.mcap"], "output"),
    (["study", "seq-vs-fixed", "--runs", "1", "--steps", "20", "--csv", "OUT.csv"], "--csv"),
    (["study", "seq-vs-fixed", "--runs", "1", "--steps", "20", "--markdown", "OUT.md"], "--markdown"),
    (["montecarlo", str(SMALL), "--runs", "1", "--serial", "-q", "-o", "OUT.csv"], "--output"),
    (["montecarlo", str(SMALL), "--runs", "1", "--serial", "-q", "--summary", "OUT.csv"], "--summary"),
    (["montecarlo", str(SMALL), "--runs", "1", "--serial", "-q", "--plot", "OUT.png"], "--plot"),
]


@pytest.mark.parametrize("argv, flag", WRITERS, ids=[" ".join(a[:2]) + " " + f for a, f in WRITERS])
def test_no_command_replaces_an_existing_file_unasked(argv, flag, small_recording, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    old = b"an earlier result the user keeps"
    argv = [a.replace("REC", str(small_recording)) for a in argv]
    for i, a in enumerate(argv):
        if a == "OUTDIR":
            (tmp_path / "out").mkdir()
            (tmp_path / "out" / "index.html").write_bytes(old)
            argv[i] = str(tmp_path / "out")
        elif a.startswith("OUT."):
            argv[i] = str(tmp_path / a)
            (tmp_path / a).write_bytes(old)
    before = _snapshot(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and f"ssa-sim: error: {flag}: " in err and "exists; give --overwrite" in err, err
    assert _snapshot(tmp_path) == before


def test_overwrite_replaces(small_recording, tmp_path):
    out = tmp_path / "m.csv"
    out.write_text("old")
    assert main(["replay", str(small_recording), "--metrics-csv", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("step")


@pytest.mark.parametrize("where", ["parser", "command", "import"])
def test_ctrl_c_at_any_moment_is_130_and_one_line(where, capsys, monkeypatch):
    import cli.main as cli_main
    import cli.validate

    def interrupt(*a, **k):
        if where == "import":  # what numpy raises when Ctrl-C lands inside its import
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise ImportError("IMPORTANT: PLEASE READ THIS FOR ADVICE ON HOW TO SOLVE THIS ISSUE!") from exc
        raise KeyboardInterrupt

    if where == "parser":
        monkeypatch.setattr(cli_main, "build_parser", interrupt)
    else:
        monkeypatch.setattr(cli.validate, "run", interrupt)
        monkeypatch.setattr(cli_main, "build_parser", cli_main.build_parser)
    code = cli_main.main(["validate", str(SMALL)])
    err = capsys.readouterr().err
    assert code == 130 and err == "ssa-sim: interrupted\n"


@pytest.mark.parametrize("argv, message", [
    (["replay", "REC", "--metrics-csv", "/dev/full"], "not a regular file"),
    (["run", str(SMALL), "-q", "-o", "/proc/ssa-sim-test.mcap"], "cannot be written"),
    (["run", str(SMALL), "-q", "-o", "/sys/ssa-sim-test.mcap"], "cannot be written"),
    (["run", str(SMALL), "-q", "-o", "x" * 251 + ".mcap"], "File name too long"),
    (["replay", "REC", "--metrics-csv", "y" * 300 + ".csv"], "File name too long"),
], ids=["dev-full", "proc", "sys", "long-name", "long-csv-name"])
def test_unwritable_outputs_exit_2_naming_the_path_and_leave_nothing(argv, message, small_recording, tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    dev = Path("/dev/full")
    before = dev.stat().st_rdev if dev.exists() else None
    code = main([a.replace("REC", str(small_recording)) for a in argv] + ["--overwrite"])
    err = capsys.readouterr().err
    flag = "--metrics-csv" if "--metrics-csv" in argv else "--output"
    assert code == 2 and f"{flag}: " in err and message in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []
    if before is not None:
        assert dev.is_char_device() and dev.stat().st_rdev == before


def test_disk_full_during_the_run_exits_2_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import errno

    from ssa.io.writer import Recorder

    real = Recorder.write_step
    calls = iter(range(10**6))

    def full(self, record):
        if next(calls) == 5:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.partial_path))
        return real(self, record)

    monkeypatch.setattr(Recorder, "write_step", full)
    out = tmp_path / "r.mcap"
    code = main(["run", str(SMALL), "-q", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and f"--output: '{out}' could not be written (No space left on device)" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, flag", [
    (["report", "REC", "-o", ""], "--output"),
    (["replay", ""], "FILE"),
    (["replay", "REC", "--cell", "3", "--csv", " "], "--csv"),
    (["export-foxglove", "REC", ""], "OUT.mcap"),
    (["catalog", "inspect", "TLE", "--epoch", ""], "--epoch"),
    (["run", ""], "scenario"),
    (["study", "seq-vs-fixed", "--csv", ""], "--csv"),
    (["montecarlo", "sbss-paper", "--runs", "1", "--record-dir", ""], "--record-dir"),
])
def test_an_empty_argument_is_refused_naming_it(argv, flag, tmp_path, monkeypatch):
    """Before, report -o '' wrote the default report and --epoch '' skipped the projection."""
    from tests.mutants import run_cli

    rec = tmp_path / "r.mcap"
    rec.write_bytes(b"")
    tle = Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle"
    argv = [str(rec) if a == "REC" else str(tle) if a == "TLE" else a for a in argv]
    monkeypatch.chdir(tmp_path)
    code, _out, err = run_cli(argv)
    assert code == 2 and err.startswith(f"ssa-sim: error: {flag}: ") and "is empty; expected a value" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]


_PERFECT = """name = "perfect"
[simulation]
epoch = "2011-03-20T00:00:00"
duration_s = 600.0
[domain]
n_rings = 4
n_sectors = 6
[[objects]]
id = 1
label = "G"
a_km = 42164.17
longitude_deg = 10.0
[[sensors]]
id = 1
kind = "ground"
longitude_deg = 0.0
field_of_regard = { range_km = 40000.0, half_angle_deg = 80.0 }
likelihood = { matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] }
[[prior.override]]
cells = [18]
probabilities = [0.5, 0.5, 0.0]
"""


@pytest.mark.parametrize("record", [True, False])
def test_an_observation_the_belief_rules_out_stops_the_run_with_exit_2(record, tmp_path, capsys, monkeypatch):
    """A perfect classifier looking at a G object in a cell whose prior gives G probability 0:
    no state explains the observation (0/0). validate warns of the likelihood's zeros; run says
    where the model broke and what to change, exit 2, no traceback, nothing written (it was a
    ValueError, exit 1 and a traceback)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "perfect.toml").write_text(_PERFECT)
    assert main(["validate", "perfect.toml"]) == 0
    assert "sensors[0].likelihood: P(Y = y | X = x) = 0 for (x, y) in [(0, 1)," in capsys.readouterr().err
    rc = main(["run", "perfect.toml", "-q", *([] if record else ["--no-record"])])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert ("ssa-sim: error: run stopped: step 0 (t = 0 s): the observations of cell 18 fused into sensor 1 "
            "(ground-1)'s map rule out every state its belief allows") in err, err
    assert "give every likelihood entry > 0" in err
    assert err.rstrip().endswith("no recording written") == record
    assert sorted(p.name for p in tmp_path.iterdir()) == ["perfect.toml"]


def test_the_same_run_from_python_raises_model_error(tmp_path):
    import warnings

    from ssa import simulate
    from ssa.errors import InputError, ModelError

    (tmp_path / "perfect.toml").write_text(_PERFECT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ModelError, match=r"^step 0 \(t = 0 s\): the observations of cell 18") as info:
            simulate(str(tmp_path / "perfect.toml"))
    assert isinstance(info.value, InputError)


def test_sigterm_stops_an_export_with_130_and_leaves_no_partial_file(tmp_path):
    """SIGTERM, as Ctrl-C, gives exit 130 and one line, and the export's temporary file goes
    (it was left behind: a 3 MB hidden .partial, exit 143)."""
    rec = tmp_path / "day.mcap"
    assert _cli("run", "sbss-paper", "--duration", "86400", "-o", str(rec), "-q", cwd=tmp_path).returncode == 0
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "export-foxglove", str(rec), "scene.mcap"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.name.endswith(".partial") for p in tmp_path.iterdir()):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert stderr.strip() == "ssa-sim: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["day.mcap"]
