"""``ssa-sim run --set PATH=VALUE``: values read as TOML, checked by the scenario schema,
bad ones refused with exit 2 naming the path, and no recording left behind."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader

from cli.main import main


@pytest.mark.parametrize("item, words", [
    ("tracking.enabld=true", ["tracking.enabld", "did you mean 'enabled'"]),
    ("tracking.looks_per_step=0", ["tracking.looks_per_step", ">= 1"]),
    ("tracking.allocation=greedy", ["tracking.allocation"]),
    ("tracking.look_horizon='week'", ["tracking.look_horizon", "step", "orbit"]),
    ("tracking.track_evidence='maybe'", ["tracking.track_evidence", "true or false"]),
    ("sensors[0].measurement.range_sigma_km=-1.0", ["sensors", "range_sigma_km"]),
    ("sensors[0].measurement.range_sigma_km=nan", ["range_sigma_km", "expected a number in [1e-05, 100] km, or inf"]),
    ("sensors[0].measurement.range_sigma_km=-inf", ["range_sigma_km", "expected a number in [1e-05, 100] km, or inf"]),
    ("tracking.enabled", ["--set", "PATH=VALUE"]),
    ("=true", ["--set", "PATH=VALUE"]),
    ("sensors[-1].name=x", ["'sensors[-1]'", "no negative indices"]),
])
def test_bad_set_exits_2_naming_it(item, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(["run", "leo-meo-mix", "--duration", "600", "--set", item, "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("argv, words", [
    (["--duration", "600", "--set", "simulation.duration_s=1200"], ["--duration: 600", "simulation.duration_s=1200"]),
    (["--duration", "600", "--set", "simulation.duration_sidereal_days=0.1"], ["--duration: 600"]),
    (["--duration", "600", "--seed", "3", "--set", "simulation.seed=4"], ["--seed: 3", "simulation.seed=4"]),
    (["--duration", "600", "--step", "30", "--set", "simulation.step_s=60.0"], ["--step: 30"]),
    (["--set", "simulation.duration_s=600", "--set", "simulation.duration_sidereal_days=0.01"],
     ["'simulation.duration_s' and 'simulation.duration_sidereal_days'", "give one of them"]),
])
def test_one_value_set_twice_is_refused(argv, words, tmp_path, capsys, monkeypatch):
    """A flag and a --set of the same value, or two --set of alternatives: one would be lost silently."""
    monkeypatch.chdir(tmp_path)
    rc = main(["run", "leo-meo-mix", *argv, "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and "give one of them" in err
    for w in words:
        assert w in err, (w, err)
    assert not list(tmp_path.iterdir())


def test_set_turns_tracking_on_and_the_recording_has_its_topics(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "t.mcap"
    assert main(["run", "leo-meo-mix", "--duration", "1800", "--set", "tracking.enabled=true",
                 "--set", "sensors[3].measurement.range_sigma_km=inf", "-o", str(out), "-q"]) == 0
    with open(out, "rb") as fh:
        topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert {"/ssa/tracks", "/ssa/measurements"} <= topics


@pytest.mark.parametrize("command", [["run", "--no-record", "-q"], ["validate"]])
def test_warnings_an_override_settles_are_not_printed(command, tmp_path, capsys, monkeypatch):
    """geo-catalog warns of two of its catalog's objects; with its catalogs removed by --set
    there is nothing to warn of, and nothing is printed (it used to warn of the file's catalog)."""
    monkeypatch.chdir(tmp_path)
    assert main([command[0], "geo-catalog", *command[1:], "--set", "simulation.duration_s=600"]) == 0
    assert capsys.readouterr().err.count("ssa-sim: warning: scenario builtin:geo-catalog: catalogs[0]:") == 2
    assert main([command[0], "geo-catalog", *command[1:], "--set", "simulation.duration_s=600",
                 "--set", "catalogs=[]"]) == 0
    assert "warning" not in capsys.readouterr().err
