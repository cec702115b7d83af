"""``ssa-sim montecarlo``: outputs, exit codes and messages; nothing written on bad input."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from ssa.errors import InputError
from ssa.study import Table, run_seeds

SMALL = str(Path(__file__).resolve().parents[1] / "data" / "scenario_small.toml")
FAST = ["montecarlo", SMALL, "--runs", "2", "--duration", "600", "--serial", "-q"]


def _squeeze(text: str) -> str:
    """Table text with the alignment padding collapsed to single spaces."""
    return re.sub(r" {2,}", " ", text)


def test_csv_summary_series_and_plot(tmp_path, capsys):
    out, summ, ser, png = (tmp_path / n for n in ("runs.csv", "summary.csv", "series.csv", "plot.png"))
    argv = [*FAST, "--sweep", "decision.gamma=0.02,0.2", "--seed", "9", "-o", str(out), "--summary", str(summ),
            "--series", str(ser), "--series-points", "3", "--plot", str(png), "--metric", "observations",
            "--metric", "J_mean"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "| point | decision.gamma | runs | failed | observations | J_mean |" in _squeeze(cap.out)
    lines = [line for line in cap.out.splitlines() if line.startswith("|")]
    assert len(lines) == 4 and len({len(line) for line in lines}) == 1  # aligned columns
    assert " [-" not in cap.out
    assert f"wrote {out}" in cap.err
    header = out.read_text().splitlines()[0]
    assert header.startswith("point,run,seed,decision.gamma,status,error,steps,missed,false,misclassified")
    t = Table.read_csv(out)
    assert len(t) == 4 and list(t["seed"]) == run_seeds(9, 2) * 2 and set(t["status"]) == {"ok"}
    s = Table.read_csv(summ)
    assert list(s["decision.gamma"]) == [0.02, 0.2] and list(s["runs"]) == [2, 2]
    assert "observations_lo" in s.columns and "J_mean_hi" in s.columns
    assert len(Table.read_csv(ser)) == 4 * 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png", "runs.csv", "series.csv", "summary.csv"]


def test_set_applies_to_every_point_and_run(tmp_path, capsys):
    """--set turns tracking on for every run: each run's recording has the tracking topics, and the
    per-run table equals the one of a scenario file that says the same."""
    from mcap.reader import make_reader

    rec = tmp_path / "rec"
    rec.mkdir()
    out = tmp_path / "runs.csv"
    assert main([*FAST, "--set", "tracking.enabled=true", "--sweep", "decision.gamma=0.02,0.2",
                 "--record-dir", str(rec), "-o", str(out)]) == 0
    files = sorted(rec.iterdir())
    assert len(files) == 4
    for f in files:
        with open(f, "rb") as fh:
            topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
        assert {"/ssa/tracks", "/ssa/measurements"} <= topics
    text = Path(SMALL).read_text(encoding="utf-8") + "\n[tracking]\nenabled = true\n"
    (tmp_path / "tracked.toml").write_text(text, encoding="utf-8")
    out2 = tmp_path / "runs2.csv"
    assert main(["montecarlo", str(tmp_path / "tracked.toml"), *FAST[2:], "--sweep", "decision.gamma=0.02,0.2",
                 "-o", str(out2)]) == 0
    a, b = Table.read_csv(out), Table.read_csv(out2)
    for col in ("seed", "missed", "false", "misclassified", "observations"):
        assert list(a[col]) == list(b[col]), col
    capsys.readouterr()


def test_tracking_columns_equal_what_replay_reads_from_each_recording(tmp_path, capsys):
    """With tracking on, the per-run table's looks, custody and error columns equal the
    replay's own reading of each run's recording (computed from the recorded topics)."""
    from ssa.replay import open_recording
    from ssa.replay.tracking import CONFIRMED, custody_timeline, looks, track_errors, tracking_data
    from ssa.study.runs import TRACKING_METRICS

    rec_dir = tmp_path / "rec"
    rec_dir.mkdir()
    out = tmp_path / "runs.csv"
    assert main(["montecarlo", "leo-meo-mix", "--runs", "2", "--duration", "5400", "--serial", "-q",
                 "--set", "tracking.enabled=true", "--sweep", "tracking.looks_per_step=2,8",
                 "--record-dir", str(rec_dir), "-o", str(out)]) == 0
    capsys.readouterr()
    table = Table.read_csv(out)
    assert set(TRACKING_METRICS) <= set(table.columns)
    files = sorted(rec_dir.iterdir())
    assert len(files) == len(table) == 4
    for i, path in enumerate(files):  # named by point and run: the table's order
        row = {c: table[c][i] for c in TRACKING_METRICS}
        with open_recording(path) as rec:
            lk, cust, err = looks(rec), custody_timeline(rec), track_errors(rec)
            conf = (tracking_data(rec).tracks.status == CONFIRMED) & err.has_object
        tracked = np.isfinite(cust.fraction)
        assert tracked.any() and conf.any()
        assert row["search_looks"] == lk.search.sum() and row["track_looks"] == lk.track.sum()
        assert row["objects_tracked"] == tracked.sum()
        np.testing.assert_allclose(row["custody_mean"], cust.fraction[tracked].mean(), rtol=1e-9)
        np.testing.assert_allclose(row["custody_min"], cust.fraction[tracked].min(), rtol=1e-9)
        np.testing.assert_allclose(row["error_median_km"], np.median(err.error_km[conf]), rtol=1e-9)


@pytest.mark.parametrize("extra, words", [
    (["--set", "simulation.duration_s=100"], "--duration: 600 and --set simulation.duration_s=100"),
    (["--set", "decision.gamma=0.1", "--sweep", "decision.gamma=0.02,0.2"], "also swept by --sweep decision.gamma"),
    (["--set", "decision.gamma=-1"], "decision.gamma"),
    (["--sweep", "simulation.duration_s=300,900"], "--duration: 600 and --sweep simulation.duration_s set the same"),
    (["--sweep", "simulation.duration_sidereal_days=0.01"], "--duration: 600 and --sweep "
                                                            "simulation.duration_sidereal_days set the same"),
    (["--step", "60", "--sweep", "simulation.step_s=30,120"], "--step: 60 and --sweep simulation.step_s set the same"),
    (["--sweep", "simulation.seed=1,2"], "--sweep simulation.seed: each run's seed comes from the master seed"),
])
def test_bad_set_exits_2(tmp_path, capsys, extra, words):
    assert main([*FAST, *extra, "-o", str(tmp_path / "r.csv")]) == 2
    assert words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_failed_runs_exit_3_and_are_listed(tmp_path, capsys):
    rec = tmp_path / "rec"
    rec.mkdir()
    seed = run_seeds(1, 2)[1]
    (rec / f"small_p000_r0001_seed{seed}.mcap").mkdir()  # this run cannot write its recording
    out = tmp_path / "runs.csv"
    assert main([*FAST, "--record-dir", str(rec), "-o", str(out), "--overwrite"]) == 3  # let the run meet the directory
    err = capsys.readouterr().err
    assert "1 of 2 runs failed" in err and f"point 0 run 1 random seed {seed}" in err and "directory" in err
    t = Table.read_csv(out)
    assert list(t["status"]) == ["ok", "failed"]
    assert (rec / f"small_p000_r0000_seed{run_seeds(1, 2)[0]}.mcap").is_file()


def test_sweep_points_warnings_are_ssa_sim_warning_lines(tmp_path, capsys):
    """A sweep point whose settings change nothing is warned of once, as ssa-sim run prints
    a warning (one line, no source path); a value that is fine in some points is not warned
    of on its own."""
    argv = ["montecarlo", "leo-meo-mix", "--runs", "1", "--serial", "-q", "--duration", "120",
            "--sweep", "tracking.enabled=false,true", "--sweep", "tracking.kappa=1,2", "-o", str(tmp_path / "m.csv")]
    assert main(argv) == 0
    err = capsys.readouterr().err.strip().splitlines()
    warned = [line for line in err if line.startswith("ssa-sim: warning") or "Warning" in line or ".py:" in line]
    assert warned == ["ssa-sim: warning: scenario builtin:leo-meo-mix after override tracking.enabled=false, "
                      "tracking.kappa=2: tracking.kappa: set, but tracking is off (tracking.enabled = false): no "
                      "effect"], err


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--runs", "0"], "--runs"),
        (["--workers", "0"], "--workers"),
        (["--dask-local", "0"], "--dask-local"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers and --scheduler"),
        (["--seed", "-3"], "--seed"),
        (["--sweep", "decision.gama=0.1"], "decision.gama"),
        (["--sweep", "decision.gamma=x"], "decision.gamma"),
        (["--sweep", "decision.max_obs=1.5"], "decision.max_obs"),
        (["--sweep", "sensors.count=9"], "sensors.count"),
        (["--sweep", "decision.gamma=0.1", "--sweep", "decision.gamma=0.2"], "swept twice"),
        (["--metric", "nope"], "--metric 'nope'"),
        (["--plot-x", "decision.gamma"], "--plot-x"),
        (["-o", "/nonexistent-dir/r.csv"], "--output"),
        (["-o", "{tmp}/r.txt"], "--output"),
        (["-o", "{tmp}"], "--output"),
        (["--plot", "{tmp}/p.gif"], "--plot"),
        (["-o", "{tmp}/a.csv", "--summary", "{tmp}/a.csv"], "distinct"),
        (["--record-dir", "{tmp}/missing"], "missing' does not exist; expected an existing directory"),
        (["--duration", "-5"], "simulation.duration_s"),
        (["--series-points", "0"], "--series-points"),
    ],
)
def test_bad_input_exit_2_names_the_field_writes_nothing(tmp_path, capsys, extra, field):
    extra = [e.replace("{tmp}", str(tmp_path)) for e in extra]
    argv = [*FAST[:-2], *extra, "-q"]
    if "--workers" not in extra and "--dask-local" not in extra and "--scheduler" not in extra:
        argv.append("--serial")
    before = sorted(tmp_path.iterdir())
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert sorted(tmp_path.iterdir()) == before


def test_unknown_scenario_exit_2(capsys):
    assert main(["montecarlo", "no-such-scenario", "--runs", "2"]) == 2
    assert "no-such-scenario" in capsys.readouterr().err


def test_parquet_needs_pyarrow(tmp_path, capsys):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert main([*FAST, "-o", str(tmp_path / "r.parquet")]) == 2
        assert "pyarrow" in capsys.readouterr().err and not list(tmp_path.iterdir())
    else:
        assert main([*FAST, "-o", str(tmp_path / "r.parquet")]) == 0
        assert (tmp_path / "r.parquet").is_file()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only directories")
def test_unwritable_directory(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert main([*FAST, "-o", str(ro / "r.csv")]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)


def test_subprocess_no_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "cli.main", "montecarlo", SMALL, "--runs", "2", "--sweep",
                        "decision.gamma=oops", "-o", str(tmp_path / "r.csv")], capture_output=True, text=True,
                       cwd=Path(__file__).parents[2])
    assert p.returncode == 2 and "decision.gamma" in p.stderr and "Traceback" not in p.stderr
    assert not list(tmp_path.iterdir())


def test_unreachable_scheduler_exit_2(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    out = tmp_path / "r.csv"
    argv = ["montecarlo", SMALL, "--runs", "1", "--duration", "300", "--scheduler", "tcp://127.0.0.1:9", "-o", str(out),
            "--connect-timeout", "1"]
    t0 = time.monotonic()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "connecting to the Dask scheduler at tcp://127.0.0.1:9 (up to 1 s" in err
    assert "ssa-sim: error: --scheduler tcp://127.0.0.1:9: cannot connect" in err and "Traceback" not in err
    assert not out.exists()
    assert time.monotonic() - t0 < 20


def _interrupt_when_runs_finished(tmp_path, engine: list[str], sig: int, finished: int = 2):
    """Start a 40-run study in a subprocess, send ``sig`` once ``finished`` recordings exist;
    returns (process, stdout, stderr, per-run table path, recording directory).

    A recording is closed before its run's row reaches the parent, so a signal sent as the
    first recording appears can find no finished row; by the time the second run (one worker,
    in order) has closed its recording, the first run's row has long arrived."""
    rec, out, summ = tmp_path / "rec", tmp_path / "runs.csv", tmp_path / "summary.csv"
    rec.mkdir()
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2])}
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "montecarlo", SMALL, "--runs", "40", "--duration",
                             "7200", *engine, "-q", "--record-dir", str(rec), "-o", str(out), "--summary", str(summ)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(rec.glob("*.mcap"))) < finished and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return proc, stdout, stderr, out, rec


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_study_writes_the_finished_runs_and_exits_130(tmp_path, sig):
    proc, stdout, stderr, out, rec = _interrupt_when_runs_finished(tmp_path, ["--workers", "1"], sig)
    assert proc.returncode == 130, stderr
    assert "interrupted after" in stderr and "Traceback" not in stderr
    t = Table.read_csv(out)
    assert len(t) == 40 and list(t["run"]) == list(range(40))
    status = list(t["status"])
    n_ok = status.count("ok")
    assert n_ok >= 1 and status.count("not run") >= 1 and set(status) == {"ok", "not run"}
    assert status == ["ok"] * n_ok + ["not run"] * (40 - n_ok)  # one worker: runs finish in order
    assert all(t["missed"][i] == t["missed"][i] for i in range(n_ok))  # the finished rows keep their metrics
    assert f"interrupted after {n_ok} of 40 runs" in stderr
    s = Table.read_csv(tmp_path / "summary.csv")
    assert list(s["runs"]) == [n_ok] and list(s["failed"]) == [0]
    assert f"| 0 | {n_ok} | 0 |" in _squeeze(stdout)
    assert not [p.name for p in rec.iterdir() if p.name.endswith(".partial")]  # the stopped run left nothing
    # a run whose recording was closed just before the signal, but whose row had not arrived, is "not run"
    assert len(list(rec.glob("*.mcap"))) >= n_ok


@pytest.mark.slow
def test_interrupted_serial_study_keeps_the_finished_runs(tmp_path):
    proc, stdout, stderr, out, rec = _interrupt_when_runs_finished(tmp_path, ["--serial"], signal.SIGINT)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    status = list(Table.read_csv(out)["status"])
    n_ok = status.count("ok")
    assert n_ok >= 1 and status == ["ok"] * n_ok + ["not run"] * (40 - n_ok)


def test_engine_flags():
    from cli.montecarlo import make_engine
    from ssa.study import Engine

    assert make_engine().kind == "process"
    assert make_engine(workers=3).workers == 3
    assert make_engine(dask_local=2) == Engine("dask", workers=2)
    assert make_engine(scheduler="tcp://127.0.0.1:1").address == "tcp://127.0.0.1:1"
    assert make_engine(serial=True).kind == "serial"
    with pytest.raises(InputError, match="--workers and --scheduler"):
        make_engine(workers=2, scheduler="tcp://x:1")
    with pytest.raises(InputError, match="^--workers must be a positive integer"):
        make_engine(workers=0)
    with pytest.raises(InputError, match="^--dask-local"):
        make_engine(dask_local=0)


def test_library_errors_reach_the_user_under_the_flag_they_typed(capsys):
    code = main(["montecarlo", SMALL, "--runs", "1", "--serial", "--sweep", "decision.gamma="])
    err = capsys.readouterr().err
    assert code == 2 and "ssa-sim: error: --sweep decision.gamma: empty value" in err


def test_absurd_run_counts_are_refused_before_anything_is_allocated(capsys):
    t0 = time.monotonic()
    code = main(["montecarlo", SMALL, "--runs", "1000000000", "--serial", "--sweep", "decision.gamma=0.01,0.05"])
    err = capsys.readouterr().err
    assert code == 2 and "ssa-sim: error: --runs: 1000000000 x 2 sweep point(s) = 2e+09 runs; at most 1,000,000" in err
    assert time.monotonic() - t0 < 10
