"""``ssa-sim study seq-vs-fixed``: tables printed, files written, bad input exits 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cli.main import main

FAST = ["--runs", "2", "--steps", "60"]


def test_prints_both_tables(capsys):
    assert main(["study", "seq-vs-fixed", *FAST, "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "Table 5.2" in out and "Table 5.1" in out
    for name in ("sequential", "fixed-1", "fixed-2", "fixed-3", "fixed-4"):
        assert f"\n| {name} " in out
    assert "64.49" in out and "40.43" in out  # Wang (2011)'s printed values beside
    assert "2 runs, random seed 4" in out
    # 60 steps are far from Wang's 800: every table with Wang's values says they differ, and where to read why
    assert out.count('docs/grid-study.md ("Differences, and why") explains why') == 3
    assert " [-" not in out  # no interval below 0 (counts, entropies and shares are >= 0)
    for block in out.split("\n\n"):
        if block.startswith("|"):
            assert len({len(line) for line in block.splitlines()}) == 1  # aligned columns


def test_writes_markdown_and_csv(tmp_path, capsys):
    md, csv = tmp_path / "t.md", tmp_path / "t.csv"
    argv = ["study", "seq-vs-fixed", *FAST, "--policies", "sequential,fixed-2", "--markdown", str(md), "--csv", str(csv)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert md.read_text() == out
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("policy,run,") and len(rows) == 1 + 2 * 2
    head = rows[0].split(",")
    for r in rows[1:]:  # counts as integers, not 3.0
        cells = dict(zip(head, r.split(",")))
        assert all(cells[k].isdigit() for k in ("n_m", "n_f", "n_i", "n_objects", "n_decided", "observations"))
    assert {r.split(",")[0] for r in rows[1:]} == {"sequential", "fixed-2"}


def test_fixed_complete_variants(capsys):
    assert main(["study", "seq-vs-fixed", "--runs", "1", "--steps", "50", "--policies", "sequential,fixed-1", "--fixed-complete"]) == 0
    out = capsys.readouterr().out
    assert "\n| fixed-1-complete |" in out and "\n| sequential " in out


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--runs", "0"], "--runs"),
        (["--runs", "-5"], "--runs"),
        (["--steps", "0"], "--steps"),
        (["--max-obs", "0"], "--max-obs"),
        (["--seed", "-1"], "--seed"),
        (["--gamma", "-0.1"], "--gamma"),
        (["--policies", "fixed-x"], "--policies"),
        (["--policies", "sequential,sequential"], "--policies"),
        (["--markdown", "/nonexistent-dir/x.md"], "--markdown"),
        (["--max-obs", "51"], "--max-obs must be an integer in 1..50"),
        (["--csv", "out/"], "--csv: 'out/' names a directory"),
        (["--csv", "x.txt"], "--csv: 'x.txt': expected a file name ending in .csv"),
        (["--markdown", "x.txt"], "--markdown: 'x.txt': expected a file name ending in .md"),
    ],
)
def test_bad_values_exit_2_naming_the_field(extra, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["study", "seq-vs-fixed", "--runs", "1", "--steps", "10", *extra]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written (a name ending in / was written as a file before)


def test_non_integer_runs_is_an_argparse_error():
    with pytest.raises(SystemExit) as exc:
        main(["study", "seq-vs-fixed", "--runs", "many"])
    assert exc.value.code == 2


def test_entry_point_bad_runs_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "cli.main", "study", "seq-vs-fixed", "--runs", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "--runs" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""
