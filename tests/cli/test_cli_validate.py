"""``ssa-sim validate`` and ``ssa-sim scenarios``: the malformed corpus, built-ins, exit codes."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from tests.bad_scenarios import CASES, CORPUS_DIR, FILE_CASES, VALID_BASE
from cli.main import main
from ssa.scenario import builtin_names, load_scenario, parse_scenario

REPO = Path(__file__).resolve().parents[2]


def _cli(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "cli.main", *argv], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=120)


def test_corpus_is_indexed_and_large_enough():
    files = {p.name for p in CORPUS_DIR.glob("*.toml")} - {"EXPECTED.toml"}
    indexed = {p.name for p, _ in FILE_CASES}
    assert files == indexed
    assert len(CASES) >= 25


def test_corpus_base_is_valid(capsys):
    assert main(["validate", str(VALID_BASE)]) == 0
    assert "cells:    48" in capsys.readouterr().out


@pytest.mark.parametrize("path,expected", CASES, ids=[p.stem for p, _ in CASES])
def test_bad_scenario_in_process(path, expected, capsys):
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("ssa-sim: error: ")
    assert expected in err
    assert "Traceback" not in err


#: one case per kind of failure, run through a real process by default (all: -m slow)
SUBPROCESS_SAMPLE = ["toml_syntax", "not_utf8", "n_rings_string", "missing_domain", "unknown_region_key",
                     "sensor_kind_unknown", "ground_orbital_elements", "perigee_inside_earth",
                     "duplicate_sensor_id", "step_gt_duration", "nested_arrays_deep", "utf8_bom", "steps_1e9",
                     "sensors_1e5"]


def _run_corpus_in_subprocesses(cases) -> list:
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    procs, pending, results = [], list(cases), []
    while pending or procs:
        while pending and len(procs) < 2:
            path, expected = pending.pop()
            p = subprocess.Popen([sys.executable, "-m", "cli.main", "validate", str(path)], cwd=REPO, env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            procs.append((p, path, expected))
        p, path, expected = procs.pop(0)
        out, err = p.communicate(timeout=120)
        results.append((path.name, p.returncode, expected in err, "Traceback" in err, out, err))
    return [r for r in results if r[1] != 2 or not r[2] or r[3] or r[4]]


def test_bad_scenarios_in_subprocesses_sample():
    cases = [c for c in CASES if c[0].stem in SUBPROCESS_SAMPLE]
    assert len(cases) == len(SUBPROCESS_SAMPLE)
    assert _run_corpus_in_subprocesses(cases) == []


@pytest.mark.slow
def test_bad_scenarios_in_subprocesses_all():
    assert _run_corpus_in_subprocesses(CASES) == []


def test_validate_builtins_subprocess():
    for name in builtin_names():
        proc = _cli("validate", name)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith(f"scenario: {name} (builtin:{name})")
        assert "Traceback" not in proc.stderr


def test_validate_summary_lines(capsys):
    assert main(["validate", "sbss-paper"]) == 0
    out = capsys.readouterr().out.splitlines()
    s = load_scenario("sbss-paper")
    assert out[1].startswith(f"cells:    {s.n_cells} ")
    assert out[2] == "sensors:  5 (1 space, 4 ground)"
    assert out[3].startswith("objects:  4 ")
    assert out[4].startswith(f"steps:    {s.n_steps} x 10 s")


def test_validate_checks_set_overrides_as_run_would(capsys):
    assert main(["validate", "sbss-paper", "--set", "simulation.step_s=60"]) == 0
    out = capsys.readouterr().out.splitlines()
    from ssa.scenario import scenario_with

    n = scenario_with(load_scenario("sbss-paper"), {"simulation.step_s": 60.0}).n_steps
    assert n < load_scenario("sbss-paper").n_steps and out[4].startswith(f"steps:    {n} x 60 s"), out[4]
    assert main(["validate", "leo-meo-mix", "--set", "belief.transition=keplerian-advecton"]) == 2
    err = capsys.readouterr().err
    assert "belief.transition: expected one of" in err and "Traceback" not in err
    assert main(["validate", "leo-meo-mix", "--set", "tracking.enabled"]) == 2
    assert "--set: 'tracking.enabled': expected PATH=VALUE" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["run", "leo-meo-mix", "--set", "tracking.enabled", "true"],  # argparse: "unrecognized arguments"
    ["run", "--set", "tracking.enabled", "true"],  # argparse: 'true' taken for the scenario
    ["validate", "leo-meo-mix", "--set", "tracking.enabled", "true"],
])
def test_set_with_a_space_for_the_equals_sign_says_how_to_write_it(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == ("ssa-sim: error: --set: 'tracking.enabled': expected PATH=VALUE; "
                   "write --set tracking.enabled=true (one argument)\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("arg,expected", [
    ("no-such-scenario", "available: "),
    ("missing/file.toml", "no such file"),
    ("missing.toml", "no such file"),
    (".", "not a regular file"),
])
def test_validate_unreadable(arg, expected, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["validate", arg]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    if expected == "available: ":
        for name in builtin_names():
            assert name in err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a non-root POSIX user")
def test_validate_permission_denied(tmp_path, capsys):
    p = tmp_path / "locked.toml"
    p.write_text(VALID_BASE.read_text())
    p.chmod(0)
    try:
        assert main(["validate", str(p)]) == 2
        assert "cannot read scenario file" in capsys.readouterr().err
    finally:
        p.chmod(0o600)


def test_validate_prints_warnings_but_succeeds(tmp_path, capsys):
    text = VALID_BASE.read_text().replace("[0.2, 0.7, 0.1]", "[0.5, 0.4, 0.1]")
    p = tmp_path / "weak.toml"
    p.write_text(text)
    assert main(["validate", str(p)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("scenario: small")
    assert "ssa-sim: warning:" in err and "sensors[0].likelihood" in err and "Traceback" not in err


def test_scenarios_list(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == builtin_names()
    assert all(len(line.split(maxsplit=1)) == 2 for line in out)  # every one has a description
    assert any(line.startswith("sbss-paper") and "[default]" in line for line in out)
    assert main(["scenarios", "list"]) == 0
    assert capsys.readouterr().out.splitlines() == out


@pytest.mark.parametrize("name", builtin_names())
def test_scenarios_show_parses_back(name, capsys):
    assert main(["scenarios", "show", name]) == 0
    text = capsys.readouterr().out
    tomllib.loads(text)
    assert parse_scenario(text, source="<stdout>") == load_scenario(name)


def test_scenarios_show_unknown(capsys):
    assert main(["scenarios", "show", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown built-in scenario 'nope'" in err and "sbss-paper" in err


def test_scenarios_show_subprocess_roundtrip(tmp_path):
    proc = _cli("scenarios", "show", "sbss-paper")
    assert proc.returncode == 0
    f = tmp_path / "mine.toml"
    f.write_text(proc.stdout)
    assert load_scenario(f) == load_scenario("sbss-paper")
    assert _cli("validate", str(f)).returncode == 0
    bad = _cli("scenarios", "show", "nope")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_the_validate_example_of_docs_scenario_md_is_what_validate_prints(tmp_path, capsys, monkeypatch):
    """docs/scenario.md's console block: the lines after ``$ ssa-sim validate my.toml`` are its output."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "scenario.md").read_text(encoding="utf-8")
    block = doc.split("```console\n", 1)[1].split("```", 1)[0].splitlines()
    shown = block[block.index("$ ssa-sim validate my.toml") + 1:]
    monkeypatch.chdir(tmp_path)
    assert main(["scenarios", "show", "sbss-paper"]) == 0
    (tmp_path / "my.toml").write_text(capsys.readouterr().out, encoding="utf-8")
    assert main(["validate", "my.toml"]) == 0
    assert capsys.readouterr().out.splitlines() == shown


def test_the_overrides_line_is_written_as_toml(capsys):
    assert main(["validate", "leo-meo-mix", "--set", "tracking.enabled=false", "--set",
                 "tracking.allocation=round-robin"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("overrides: ")]
    assert lines == ['overrides: tracking.enabled=false, tracking.allocation="round-robin"']


@pytest.mark.parametrize("argv, hint", [
    (["leo-meo-mx"], "(did you mean 'leo-meo-mix'?)"),
    (["leo-meo-mix", "--set", "tracking.allocation=round_robin"], "(did you mean 'round-robin'?)"),
    (["leo-meo-mix", "--set", "belief.transition=keplerian"], "(did you mean 'keplerian-advection'?)"),
])
def test_a_misspelled_name_or_choice_gets_the_closest_one(argv, hint, capsys):
    assert main(["validate", *argv]) == 2
    assert hint in capsys.readouterr().err


def test_no_hint_when_nothing_is_close(capsys):
    assert main(["validate", "leo-meo-mix", "--set", "tracking.allocation=zzz"]) == 2
    assert "did you mean" not in capsys.readouterr().err


def test_with_tracking_on_validate_says_each_sensors_measurement_noise(capsys):
    assert main(["validate", "leo-meo-mix", "--set", "tracking.enabled=true", "--set",
                 "sensors[1].measurement.range_sigma_km=inf"]) == 0
    (line,) = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("measure:  ")]
    assert line == ("measure:  range 0.05 km, bearing 0.0286 deg (ground-000E, ground-240E); angles only, bearing "
                    "0.0286 deg (ground-120E); angles only, bearing 0.00115 deg (meo-sat)")
    assert main(["validate", "leo-meo-mix"]) == 0
    assert "measure:" not in capsys.readouterr().out
