"""Numbers written beyond float64's range: refused with the literal named, in a scenario
file, a ``--set`` value and a sweep value (before, 1e400 read as inf: an angles-only sensor)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ssa.scenario import ScenarioError, parse_scenario
from ssa.scenario.loading import builtin_text
from ssa.scenario.toml_read import NumberRangeError, read_toml, toml_float
from tests.mutants import run_cli


@given(st.floats(allow_nan=False))
def test_every_float64_reads_back_as_python_reads_it(x):
    text = repr(x)
    assert read_toml(f"v = {text}")["v"] == x


@pytest.mark.parametrize("text", ["1e400", "-1e400", "1.5e309", "1e-400", "-2.5e-330", "1_0e400"])
def test_literals_beyond_the_range_are_refused(text):
    with pytest.raises(NumberRangeError) as info:
        toml_float(text)
    assert info.value.literal == text and text in str(info.value)


@pytest.mark.parametrize("text,want", [("inf", math.inf), ("-inf", -math.inf), ("+inf", math.inf), ("0.0", 0.0),
                                       ("-0.0", 0.0), ("0e10", 0.0), ("5e-324", 5e-324), ("1.7976931348623157e308",
                                                                                         1.7976931348623157e308)])
def test_what_is_written_is_kept(text, want):
    assert toml_float(text) == want


def test_nan_is_kept():
    assert math.isnan(toml_float("nan"))


def test_a_scenario_file_names_the_number_and_its_line():
    text = builtin_text("leo-meo-mix") + "\n[tracking]\nenabled = true\nprocess_noise = 1e400\n"
    line = len(text.splitlines())
    with pytest.raises(ScenarioError, match=rf"the number 1e400 is beyond float64's range .*\(line {line}\)$"):
        parse_scenario(text, "t.toml")


def test_cli_set_and_sweep_exit_2_naming_the_value(tmp_path):
    code, _out, err = run_cli(["validate", "leo-meo-mix", "--set", "sensors[0].measurement.range_sigma_km=1e400"])
    assert code == 2 and err.startswith("ssa-sim: error: --set: ") and "1e400" in err and "write inf" in err
    out = tmp_path / "mc.csv"
    code, _out, err = run_cli(["montecarlo", "leo-meo-mix", "--runs", "1", "--serial", "--duration", "600",
                               "--sweep", "decision.gamma=1e-400,0.1", "-o", str(out)])
    assert code == 2 and "--sweep decision.gamma: the number 1e-400 is too small" in err, err
    assert not out.exists()
