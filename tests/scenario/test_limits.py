"""What a run and its recording can hold: the limits of ssa.scenario.limits, at and past each bound."""

from __future__ import annotations

import pytest

from tests.bad_scenarios import VALID_BASE
from ssa.scenario import ScenarioError, load_scenario, parse_scenario, scenario_with, validate_data
from ssa.scenario.limits import (
    MAX_FILE_BYTES,
    MAX_ID,
    MAX_RUN_BYTES,
    MAX_UINT32,
    run_memory_estimate,
    too_deep,
)

BASE = VALID_BASE.read_text()


def _paths(overrides: dict) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        scenario_with(load_scenario(VALID_BASE), overrides)
    return [p.path for p in info.value.problems]


@pytest.mark.parametrize("overrides", [
    {"simulation.epoch": "1970-01-01T00:00:00"},
    {"simulation.epoch": "2016-12-31T23:59:60"},  # a leap second
    {"simulation.epoch": "2262-04-11T21:00:00"},  # the 2 h run ends before 2262-04-11T23:47:16
    {"objects[0].id": MAX_ID, "sensors[0].id": MAX_ID},
    {"populations[0].id_start": MAX_ID - 4},  # 5 objects: the last id is MAX_ID
    {"recording.keyframe_every": MAX_UINT32},
    {"simulation.step_s": 1e-9, "simulation.duration_s": 1e-7},
])
def test_values_at_the_limits_are_accepted(overrides):
    scenario_with(load_scenario(VALID_BASE), overrides)


@pytest.mark.parametrize("overrides,path", [
    ({"simulation.epoch": "1970-01-01T00:00:00+01:00"}, "simulation.epoch"),  # 1969 in UTC
    ({"simulation.epoch": "2011-03-20T23:59:60"}, "simulation.epoch"),  # that day had no leap second
    ({"simulation.epoch": "2016-12-31 23:59:60"}, "simulation.epoch"),  # a leap second, but not the T form
    ({"simulation.epoch": " 2016-12-31T23:59:60"}, "simulation.epoch"),
    ({"simulation.epoch": "2011-03-20T00:00:00\u0000"}, "simulation.epoch"),  # a NUL fromisoformat would take
    ({"simulation.epoch": "2262-04-11T23:00:00"}, "simulation.duration_s"),
    ({"objects[1].id": MAX_ID + 1}, "objects[1].id"),
    ({"sensors[1].id": MAX_ID + 1}, "sensors[1].id"),
    ({"populations[0].id_start": MAX_ID - 3}, "populations[0].id_start"),
    ({"recording.keyframe_every": MAX_UINT32 + 1}, "recording.keyframe_every"),
    ({"simulation.step_s": 0.9e-9}, "simulation.step_s"),
    ({"simulation.duration_s": 1e308}, "simulation.duration_s"),
    ({"simulation.duration_s": 1e12}, "simulation.duration_s"),  # --duration 1e12: 1.7e10 steps
    ({"objects[1].a_km": 1.1e9}, "objects[1].a_km"),
    ({"populations[0].a_km": [42164.17, 2e9]}, "populations[0].a_km[1]"),
    ({"domain.ring_edges_km": [7000.0, 2e9]}, "domain.ring_edges_km[1]"),
    ({"sensors[1].altitude_km": 1e308}, "sensors[1].altitude_km"),
    ({"objects[0].longitude_deg": -2e6}, "objects[0].longitude_deg"),
    ({"populations[0].longitude_deg": [0.0, 1e300]}, "populations[0].longitude_deg[1]"),
    ({"domain.theta_start_deg": 1e7}, "domain.theta_start_deg"),
])
def test_values_past_the_limits_name_the_field(overrides, path):
    assert _paths(overrides) == [path]


def test_memory_estimate_refuses_many_sensors_naming_sensors(monkeypatch):
    monkeypatch.setattr("ssa.scenario.model.MAX_RUN_BYTES", 2**20)  # as 30,000 sensors against 4 GiB
    data = load_scenario(VALID_BASE).model_dump(exclude_none=True)
    one = data["sensors"][1]
    data["sensors"] = [{**one, "id": k} for k in range(500)]  # 500 x 48 cells x 320 B = 7.3 MiB
    with pytest.raises(ScenarioError) as info:
        validate_data(data)
    (problem,) = info.value.problems
    assert problem.path == "sensors" and "belief maps 7.32 MiB" in problem.message and "sensor links" in problem.message
    assert "more than the limit 1 MiB" in problem.message


def test_memory_estimate_parts():
    parts = run_memory_estimate(n_steps=10, n_cells=100, n_sensors=3, n_objects=4)
    assert set(parts) == {"belief maps", "steps", "sensor links", "objects"}
    assert all(v > 0 for v in parts.values())
    # the built-ins are far below the limit
    for name in ("sbss-paper", "geo-belt", "leo-meo-mix"):
        s = load_scenario(name)
        est = run_memory_estimate(s.n_steps, s.n_cells, len(s.sensors), s.n_objects)
        assert sum(est.values()) < MAX_RUN_BYTES / 100


def test_nesting_is_checked_without_recursion():
    deep = 0
    for _ in range(100_000):
        deep = [deep]
    assert too_deep({"a": {"b": [1, [2]]}}) is None
    assert len(too_deep({"prior": {"probabilities": deep}})) == 32
    with pytest.raises(ScenarioError, match=r"prior\.probabilities: arrays or tables nested more than 32 deep"):
        validate_data({"prior": {"probabilities": deep}})
    with pytest.raises(ScenarioError, match=r"nested too deeply for the TOML reader \(at line 2\)"):
        parse_scenario('name = "x"\nv = ' + "[" * 5000 + "]" * 5000)
    with pytest.raises(ScenarioError, match=r"override path 'decision.gamma': the value nests arrays or tables"):
        scenario_with(load_scenario(VALID_BASE), {"decision.gamma": deep})


def test_a_bom_is_named():
    with pytest.raises(ScenarioError, match="byte order mark"):
        parse_scenario("\ufeff" + BASE)


def test_file_size_is_checked_before_reading(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text(BASE + "#" * MAX_FILE_BYTES)
    with pytest.raises(ScenarioError, match=r"big\.toml.*more than the limit 4 MiB for a scenario file"):
        load_scenario(big)
    ok = tmp_path / "ok.toml"
    ok.write_text(BASE + "\n" + "#" * (MAX_FILE_BYTES - len(BASE.encode()) - 10) + "\n")
    assert load_scenario(ok).n_cells == 48
