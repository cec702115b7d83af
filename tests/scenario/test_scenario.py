"""Scenario schema, loading, overrides and populations (ssa.scenario)."""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from pydantic import ValidationError
from scipy.integrate import quad

from tests.bad_scenarios import VALID_BASE
from orbits.constants import MU_EARTH, R_EARTH, R_GEO, SIDEREAL_DAY
from ssa.errors import InputError
from ssa.scenario import (
    Scenario,
    ScenarioError,
    ScenarioWarning,
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
    scenario_with,
    validate_data,
)
from ssa.sim.factories import (
    error_model_likelihood,
    likelihood_matrix,
    mean_anomaly_at_epoch,
    objects_at_epoch,
    polar_grid,
    prior_array,
)

SEED_515 = [[0.8, 0.1, 0.1], [0.2, 0.7, 0.1], [0.1, 0.15, 0.75]]
BASE_TEXT = VALID_BASE.read_text()


def small(**replace: str) -> Scenario:
    """The small valid scenario with text replacements old -> new."""
    text = BASE_TEXT
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return parse_scenario(text)


def problems(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    return [p.path for p in info.value.problems]


# --- loading ---------------------------------------------------------------------------


def test_builtins_listed_and_load():
    assert builtin_names() == ["geo-belt", "geo-catalog", "leo-meo-mix", "sbss-paper"]
    for name in builtin_names():
        s = load_scenario(name)
        assert s.source == f"builtin:{name}" and s.source_text == builtin_text(name)
        assert s.name == name
        assert parse_scenario(s.to_toml()) == s  # the writer round-trips every built-in


def test_load_path_and_str(tmp_path):
    s = load_scenario(VALID_BASE)
    assert load_scenario(str(VALID_BASE)) == s and s.source == str(VALID_BASE)
    assert s.source_text == BASE_TEXT
    # a Path is always a file, never a built-in name
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(Path(tmp_path / "sbss-paper"))
    with pytest.raises(ScenarioError, match=r"available: geo-belt, geo-catalog, leo-meo-mix, sbss-paper"):
        load_scenario("sbss-papr")
    with pytest.raises(InputError, match="not a regular file"):
        load_scenario(tmp_path)


def test_toml_syntax_error_has_line_and_column():
    with pytest.raises(ScenarioError, match=r"TOML syntax error: .*line 3, column \d+"):
        parse_scenario('name = "x"\n[simulation]\nepoch = \n', source="t.toml")


def test_equality_ignores_source():
    a = parse_scenario(BASE_TEXT, source="a")
    b = load_scenario(VALID_BASE)
    assert a == b and a.source != b.source
    assert a != small(**{"gamma = 0.05": "gamma = 0.06"})


def test_frozen():
    s = load_scenario(VALID_BASE)
    with pytest.raises(ValidationError):
        s.decision.gamma = 1.0


# --- field semantics -------------------------------------------------------------------


def test_small_scenario_properties():
    s = load_scenario(VALID_BASE)
    assert s.n_cells == 48 and s.domain.ring_count == 6 and s.n_objects == 7
    np.testing.assert_allclose(s.domain.edges, np.linspace(R_EARTH, R_EARTH + 43629.0, 7))
    assert s.simulation.duration == 7200.0 and s.n_steps == 121
    prior = prior_array(s)
    assert prior.shape == (48, 3)
    np.testing.assert_array_equal(prior[:2], [[0.9, 0.05, 0.05]] * 2)
    np.testing.assert_array_equal(prior[2:], [[0.7, 0.1, 0.2]] * 46)
    np.testing.assert_array_equal(s.decision.cost_matrix, 1.0 - np.eye(3))
    space, ground = s.sensors
    assert space.kind == "space" and ground.kind == "ground"
    assert space.comm_region == space.field_of_regard  # the seed's Gamma^c = Gamma
    assert math.isclose(space.field_of_regard.half_angle, math.pi)
    assert math.isclose(ground.longitude, math.pi / 4)
    np.testing.assert_array_equal(likelihood_matrix(space.likelihood), SEED_515)
    assert space.occulting_radius == R_EARTH
    assert space.anomaly == ("M", 0.0)
    assert s.objects[0].anomaly == ("longitude", pytest.approx(math.radians(45.0)))


def test_n_steps_matches_world():
    world = pytest.importorskip("ssa.sim.world")
    for dur, step in [(7200.0, 60.0), (7210.0, 60.0), (172328.2013, 60.0), (1.0, 1.0), (10.0, 3.0)]:
        s = small(**{"duration_s = 7200.0": f"duration_s = {dur!r}", "step_s = 60.0": f"step_s = {step!r}"})
        assert s.n_steps == world.n_steps_for(dur, step)
        # the steps cover the duration: last time >= duration, the one before < duration
        assert (s.n_steps - 1) * step >= dur - 1e-6 and (s.n_steps - 2) * step < dur


def test_sidereal_duration():
    s = small(**{"duration_s = 7200.0": "duration_sidereal_days = 2.0"})
    assert s.simulation.duration == pytest.approx(2 * 86164.1, abs=0.05)  # rotation period 23 h 56 min 4.1 s
    assert s.simulation.duration == 2 * SIDEREAL_DAY


def test_epoch_forms():
    s = load_scenario(VALID_BASE)
    # 2011-03-20 is 15053 days after 1970-01-01 (no leap seconds in Unix time)
    assert s.simulation.epoch_unix_ns == 15053 * 86400 * 10**9
    assert s.simulation.epoch_time.isot == "2011-03-20T00:00:00.000"
    off = small(**{'"2011-03-20T00:00:00"': '"2011-03-20T02:30:00+02:00"'})
    assert off.simulation.epoch_unix_ns == (15053 * 86400 + 1800) * 10**9
    native = small(**{'"2011-03-20T00:00:00"': "2011-03-20T00:00:00Z"})  # a TOML date-time
    assert native.simulation.epoch_unix_ns == s.simulation.epoch_unix_ns
    assert parse_scenario(native.to_toml()) == native


def test_labels_accept_codes():
    s = small(**{'label = "G"': "label = 2", 'label = "F"': "label = 1"})
    assert [o.label for o in s.objects] == ["G", "F"] and [o.label_code for o in s.objects] == [2, 1]
    assert "objects[0].label" in problems(BASE_TEXT.replace('label = "G"', "label = 3"))
    assert "objects[0].label" in problems(BASE_TEXT.replace('label = "G"', "label = true"))


def test_ring_edges_domain():
    s = small(**{"n_rings = 6": "ring_edges_km = [6378.137, 7000.0, 10000.0, 42000.0, 42400.0, 50000.0]"})
    assert s.domain.ring_count == 5 and s.n_cells == 40
    assert s.domain.r_min == 6378.137 and s.domain.r_max == 50000.0
    grid = polar_grid(s.domain)
    assert grid.n_cells == 40
    np.testing.assert_array_equal(grid.ring_edges, s.domain.edges)
    # a point at 41,000 km and 50 deg: ring 2 (10,000-42,000 km), sector 1 (45-90 deg)
    assert grid.cell_of(_xy(41000.0, 50.0)[None])[0] == 2 * 8 + 1
    t = small(**{"n_sectors = 8": "n_sectors = 8\ntheta_start_deg = 40.0"})
    assert t.domain.theta_start == pytest.approx(math.radians(40.0))
    assert polar_grid(t.domain).cell_of(_xy(41000.0, 50.0)[None])[0] == _polar_cell(41000.0, math.radians(50.0),
                                                                               t.domain.edges, 8, math.radians(40.0))


def test_error_model_likelihood():
    # (5.10) with weights that satisfy sum_{j != i} nu_j = 1 in every row: beta_ij = nu_j (1 - beta_ii)
    L = error_model_likelihood([0.8, 0.7, 0.75], [0.5, 0.5, 0.5])
    expected = np.array([[0.8, 0.1, 0.1], [0.15, 0.7, 0.15], [0.125, 0.125, 0.75]])
    np.testing.assert_allclose(L, expected, rtol=0, atol=1e-15)
    # the seed's (5.15) needs per-row weights: row i's weights are its off-diagonal entries
    np.testing.assert_allclose(error_model_likelihood([0.8, 0.7, 0.75], SEED_515), SEED_515, atol=1e-15)
    s = small()
    # beta_diag [0.8, 0.7, 0.75], nu [0.5, 0.25, 0.25]: row 0 splits 1:1, rows 1 and 2 split 2:1
    np.testing.assert_allclose(likelihood_matrix(s.sensors[1].likelihood),
                               [[0.8, 0.1, 0.1], [0.2, 0.7, 0.1], [0.25 * 2 / 3, 0.25 / 3, 0.75]], atol=1e-15)
    # no nu: the error mass of each row split equally
    np.testing.assert_allclose(error_model_likelihood([0.8, 0.7, 0.75]),
                               [[0.8, 0.1, 0.1], [0.15, 0.7, 0.15], [0.125, 0.125, 0.75]], atol=1e-15)


def test_weak_likelihood_is_a_warning_not_an_error():
    text = BASE_TEXT.replace("[0.2, 0.7, 0.1]", "[0.45, 0.45, 0.1]")
    with pytest.warns(ScenarioWarning, match=r"sensors\[0\]\.likelihood"):
        s = parse_scenario(text)
    assert any("sensors[0].likelihood" in w for w in s.warnings)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_scenario(VALID_BASE).warnings == []


def test_a_scenario_warning_points_at_the_callers_line(tmp_path):
    """Not at a line inside ssa.scenario: load_scenario and parse_scenario warn from the user's call."""
    path = tmp_path / "weak.toml"
    path.write_text(BASE_TEXT.replace("[0.2, 0.7, 0.1]", "[0.45, 0.45, 0.1]"))
    for call in (lambda: load_scenario(str(path)), lambda: parse_scenario(path.read_text())):
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            call()
        assert seen and all(w.filename == __file__ for w in seen), [(w.filename, w.lineno) for w in seen]


@pytest.mark.parametrize("name, words", [("", "a visible character"), ("   ", "a visible character"),
                                         ("a\tb", "control or invisible characters"), ("two\nlines", "U+000A"),
                                         ("V\u200b1", "zero-width spaces); it holds U+200B")])
def test_a_sensor_name_must_be_visible_text_on_one_line(name, words):
    from ssa.scenario import scenario_with

    with pytest.raises(ScenarioError) as info:
        scenario_with(load_scenario("leo-meo-mix"), {"sensors[0].name": name})
    assert any(p.path == "sensors[0].name" and words in p.message for p in info.value.problems), info.value


def test_two_sensors_of_one_name_are_a_warning():
    from ssa.scenario import scenario_with

    with pytest.warns(ScenarioWarning, match=r"sensors\[2\]\.name: 'A' also names sensors\[0\]"):
        s = scenario_with(load_scenario("leo-meo-mix"), {"sensors[0].name": "A", "sensors[2].name": "A"})
    assert [s.sensors[0].display_name, s.sensors[2].display_name] == ["A", "A"]


def test_object_leaving_grid_warns():
    text = BASE_TEXT.replace("a_km = 26560.0\ne = 0.01", "a_km = 40000.0\ne = 0.3")  # apogee 52,000 km
    with pytest.warns(ScenarioWarning, match=r"objects\[1\]: orbit radius"):
        parse_scenario(text)


# --- errors ------------------------------------------------------------------------------


def test_every_problem_reported_at_once():
    text = (BASE_TEXT.replace("gamma = 0.05", "gamma = -1.0").replace("n_sectors = 8", "n_sectors = 0")
            .replace("range_km = 40000.0", "range_km = 0.0"))
    assert problems(text) == ["domain.n_sectors", "decision.gamma", "sensors[1].field_of_regard.range_km"]


def test_message_format():
    with pytest.raises(ScenarioError) as info:
        parse_scenario(BASE_TEXT.replace("gamma = 0.05", "gamma = -1.0"), source="f.toml")
    text = str(info.value)
    assert text.splitlines() == ["invalid scenario f.toml (1 problem):",
                                 "  decision.gamma: expected a value > 0.0 (got -1.0)"]
    assert isinstance(info.value, InputError)


def test_unknown_key_suggests():
    with pytest.raises(ScenarioError, match=r"decision\.gama: unknown key \(did you mean 'gamma'\?\)"):
        parse_scenario(BASE_TEXT.replace("gamma = 0.05", "gama = 0.05"))


def test_cross_checks():
    base = BASE_TEXT
    # overlapping populations
    two = base + "\n[[populations]]\ncount = 3\nid_start = 103\na_km = 42164.17\n"
    assert problems(two) == ["populations[1].id_start"]
    # a count-0 population owns no ids
    assert parse_scenario(base.replace("count = 5\nid_start = 100", "count = 0\nid_start = 1")).n_objects == 2
    # a cell set twice by overrides
    dup = base.replace("cells = [0, 1]\nprobabilities = [0.9, 0.05, 0.05]",
                       "cells = [0, 1]\nprobabilities = [0.9, 0.05, 0.05]\n\n[[prior.override]]\n"
                       "cells = [1]\nprobabilities = [0.5, 0.25, 0.25]")
    assert problems(dup) == ["prior.override[1].cells[0]"]
    # population perigee: the lowest a with the highest e
    assert problems(base.replace("a_km = [42164.17, 42164.17]", "a_km = [8000.0, 42164.17]\ne = [0.0, 0.3]")) \
        == ["populations[0].a_km"]
    # min_perigee_alt_km raises the floor
    assert problems(base.replace("a_km = 26560.0\ne = 0.01", "a_km = 7000.0\ne = 0.01\nmin_perigee_alt_km = 600.0")) \
        == ["objects[1].a_km"]


def test_communication_half_angle_of_ground_sensor():
    text = BASE_TEXT.replace("half_angle_deg = 80.0 }", "half_angle_deg = 80.0 }\ncommunication = "
                             "{ range_km = 1000.0, half_angle_deg = 120.0 }")
    assert problems(text) == ["sensors[1].communication.half_angle_deg"]


# --- overrides ---------------------------------------------------------------------------


@pytest.mark.parametrize("value, shown, hint", [
    ("True", 'tracking.enabled="True"', "TOML booleans are lowercase: true"),
    ("true", 'tracking.enabled="true"', 'not the text "true" (write true without quotes)'),
    ("yes", 'tracking.enabled="yes"', "expected true or false (got 'yes')"),
])
def test_override_errors_show_values_as_toml_and_hint_at_booleans(value, shown, hint):
    from ssa.scenario import scenario_with

    with pytest.raises(ScenarioError) as info:
        scenario_with(load_scenario("leo-meo-mix"), {"tracking.enabled": value, "belief.transition": "identity"})
    text = str(info.value) + "\n" + "\n".join(str(p) for p in info.value.problems)
    assert f"after override {shown}, belief.transition=\"identity\"" in text, text
    assert hint in text, text



@pytest.mark.parametrize("path, value, shown, problem", [
    ("tracking", {"enabled": True, "kappa": -1}, "tracking={enabled = true, kappa = -1}", "tracking.kappa"),
    ("tracking", {"enabled": 1}, "tracking={enabled = 1}", "tracking.enabled"),
    ("tracking.kappa", {}, "tracking.kappa={}", "tracking.kappa"),
    ("tracking.kappa", [{}], "tracking.kappa=[{}]", "tracking.kappa"),
    ("sensors[0].measurement", {"range_sigma_km": -1, "a b": 2}, 'sensors[0].measurement={range_sigma_km = -1, '
     '"a b" = 2}', "sensors[0].measurement"),
])
def test_override_errors_show_tables_as_inline_toml(path, value, shown, problem):
    """A table given to an override is shown as the inline table the user wrote (an empty
    one raised IndexError while its message was built)."""
    from ssa.scenario import scenario_with

    with pytest.raises(ScenarioError) as info:
        scenario_with(load_scenario("leo-meo-mix"), {path: value})
    assert f"after override {shown} (" in str(info.value), str(info.value)
    assert any(str(p).startswith(problem) for p in info.value.problems)


def test_an_empty_table_override_is_that_table_with_its_defaults():
    from ssa.scenario import scenario_with

    s = scenario_with(load_scenario("leo-meo-mix"), {"tracking": {}})
    assert s.tracking_config.enabled is False and s.overrides == {"tracking": {}}


def test_with_overrides():
    s = load_scenario(VALID_BASE)
    t = s.with_overrides(duration_s=3600.0, step_s=30.0, seed=9)
    assert (t.simulation.duration_s, t.simulation.step_s, t.simulation.seed) == (3600.0, 30.0, 9)
    assert t.n_steps == 121 and t.source == s.source and t.source_text == s.source_text
    assert t.overrides == {"simulation.duration_s": 3600.0, "simulation.step_s": 30.0, "simulation.seed": 9}
    assert s.simulation.step_s == 60.0  # the original is untouched
    assert s.with_overrides() is s
    with pytest.raises(ScenarioError, match=r"simulation\.step_s: expected step_s <= the duration") as info:
        s.with_overrides(step_s=8000.0)
    assert "after override simulation.step_s=8000.0" in str(info.value)
    with pytest.raises(ScenarioError, match=r"simulation\.step_s"):
        s.with_overrides(duration_s=30.0)
    with pytest.raises(ScenarioError, match=r"simulation\.seed: expected a value >= 0"):
        s.with_overrides(seed=-1)


def test_duration_override_of_sidereal_scenario():
    s = load_scenario("sbss-paper")
    t = s.with_overrides(duration_s=600.0)
    assert t.simulation.duration == 600.0 and t.simulation.duration_sidereal_days is None
    assert t.n_steps == 61  # 600 s at 10 s steps, both ends


def test_scenario_with_paths():
    s = load_scenario(VALID_BASE)
    t = scenario_with(s, {"decision.gamma": 0.01, "sensors[0].field_of_regard.range_km": np.float64(2e4),
                          "simulation.seed": np.int64(5), "objects[1].nu_deg": 30.0})
    assert t.decision.gamma == 0.01 and t.sensors[0].field_of_regard.range_km == 2e4
    assert t.simulation.seed == 5 and type(t.simulation.seed) is int
    assert t.objects[1].anomaly == ("nu", pytest.approx(math.radians(30.0)))  # M_deg dropped
    # an optional table not given is started empty
    u = scenario_with(s, {"sensors[1].communication": {"range_km": 100.0, "half_angle_deg": 10.0}})
    assert u.sensors[1].comm_region.range_km == 100.0
    assert u.to_toml().count("communication") == 1
    assert parse_scenario(u.to_toml()) == u
    v = scenario_with(s, {"domain.ring_edges_km": [6378.137, 10000.0, 50000.0]})
    assert v.n_cells == 16


@pytest.mark.parametrize("path,value,match", [
    ("decision.gama", 0.1, r"decision\.gama: unknown key"),
    ("sensors[5].id", 1, r"index 5 out of range"),
    ("sensors.id", 1, r"'sensors' is not a table"),
    ("decision.gamma.x", 1, r"'decision\.gamma' is not a table"),
    ("decision..gamma", 1, r"cannot read ''"),
    ("sensors[0].field_of_regard.half_angle_deg", 181.0, r"sensors\[0\]\.field_of_regard\.half_angle_deg"),
    ("sensors[1].field_of_regard.half_angle_deg", 91.0, r"sensors\[1\]\.field_of_regard\.half_angle_deg"),
    ("sensors[1].a_km", 7000.0, r"sensors\[1\]\.a_km: a ground sensor takes no orbital elements"),
    ("decision.max_obs", 2.0, r"decision\.max_obs: expected an integer"),
    ("nosuch.key", 1, r"nosuch: unknown key"),
])
def test_scenario_with_errors(path, value, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_with(load_scenario(VALID_BASE), {path: value})


@settings(max_examples=40, deadline=None)
@given(gamma=st.floats(1e-6, 10.0), range_km=st.floats(1.0, 1e6), e=st.floats(0.0, 0.6),
       seed=st.integers(0, 2**63), step=st.floats(0.001, 7200.0), name=st.from_regex(r"[a-z0-9][a-z0-9._-]{0,20}", fullmatch=True),
       description=st.text(max_size=40))
def test_toml_roundtrip_property(gamma, range_km, e, seed, step, name, description):
    s = scenario_with(load_scenario(VALID_BASE), {
        "decision.gamma": gamma, "sensors[1].field_of_regard.range_km": range_km, "objects[1].e": e,
        "simulation.seed": seed, "simulation.step_s": step, "name": name, "description": description})
    back = parse_scenario(s.to_toml())
    assert back == s
    assert back.decision.gamma == gamma and back.objects[1].e == e  # floats written exactly


def test_to_toml_is_tomli_w_text_under_a_header():
    import tomli_w

    s = load_scenario(VALID_BASE)
    header, body = s.to_toml().split("\n", 1)
    assert header == f"# scenario small (from {VALID_BASE})"
    assert body == tomli_w.dumps(tomllib.loads(body))  # tomli-w's own layout, nothing hand-written
    odd = validate_data(s.model_dump(exclude_none=True), source="two\nlines.toml")
    assert odd.to_toml().startswith("# scenario small (from two lines.toml)\n")
    assert parse_scenario(odd.to_toml()) == s


# --- objects and populations ----------------------------------------------------------------


POP = """
[[populations]]
count = {count}
id_start = 1000
class_probabilities = [{pf}, {pg}]
a_km = [7500.0, 42000.0]
e = [0.0, 0.1]
omega_deg = [10.0, 20.0]
nu_deg = [-30.0, 30.0]
"""


def _with_population(count: int, pf: float) -> Scenario:
    return parse_scenario(BASE_TEXT + POP.format(count=count, pf=pf, pg=1.0 - pf))


def test_objects_at_epoch_layout():
    s = _with_population(20, 0.25)
    objs = objects_at_epoch(s, np.random.default_rng(1))
    assert len(objs) == 2 + 5 + 20
    np.testing.assert_array_equal(objs.ids[:7], [1, 2, 100, 101, 102, 103, 104])
    np.testing.assert_array_equal(objs.ids[7:], np.arange(1000, 1020))
    np.testing.assert_array_equal(objs.population, [-1, -1] + [0] * 5 + [1] * 20)
    np.testing.assert_array_equal(objs.labels[:2], [2, 1])
    assert list(objs.anomaly_kind[:7]) == ["longitude", "M"] + ["longitude"] * 5
    assert set(objs.anomaly_kind[7:]) == {"nu"}
    assert objs.anomaly_rad[1] == pytest.approx(math.radians(10.0)) and objs.omega_rad[1] == pytest.approx(math.radians(30.0))
    a, e, om, nu = objs.a_km[7:], objs.e[7:], objs.omega_rad[7:], objs.anomaly_rad[7:]
    assert np.all((a >= 7500.0) & (a <= 42000.0)) and np.all((e >= 0.0) & (e <= 0.1))
    assert np.all((om >= math.radians(10)) & (om <= math.radians(20)))
    assert np.all(np.abs(nu) <= math.radians(30))
    # the first population is on GEO exactly: a fixed range is a constant
    np.testing.assert_array_equal(objs.a_km[2:7], 42164.17)


def test_population_same_seed_same_draw():
    s = _with_population(50, 0.5)
    a = objects_at_epoch(s, np.random.default_rng(123))
    b = objects_at_epoch(s, np.random.default_rng(123))
    c = objects_at_epoch(s, np.random.default_rng(124))
    for field in ("ids", "labels", "a_km", "e", "omega_rad", "anomaly_rad", "anomaly_kind"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.a_km, c.a_km)
    # default generator: the one a run draws populations from (ssa.core.seeds)
    from ssa.core import seeds

    d = objects_at_epoch(s)
    np.testing.assert_array_equal(d.a_km, objects_at_epoch(s, seeds.population_rng(s.simulation.seed)).a_km)


@pytest.mark.parametrize("pf", [0.0, 0.3, 1.0])
def test_population_class_frequencies(pf):
    n = 20000
    objs = objects_at_epoch(_with_population(n, pf), np.random.default_rng(7))
    labels = objs.labels[objs.population == 1]
    assert labels.size == n and set(np.unique(labels)) <= {1, 2}
    frac_f = np.mean(labels == 1)
    sigma = math.sqrt(pf * (1 - pf) / n)
    assert abs(frac_f - pf) <= 5 * sigma + 1e-12


def test_mean_anomaly_against_time_of_flight():
    """M at the epoch from nu / longitude equals n * (time from perigee), by quadrature."""
    a, e, omega = 26600.0, 0.72, math.radians(270.0)
    p = a * (1 - e * e)
    h = math.sqrt(MU_EARTH * p)
    n = math.sqrt(MU_EARTH / a**3)

    def tof(nu):  # time from perigee to true anomaly nu in (-pi, pi): integral of r^2 / h
        return quad(lambda f: (p / (1 + e * math.cos(f))) ** 2 / h, 0.0, nu, epsabs=1e-10, limit=200)[0]

    theta0 = 1.234
    for nu in (-2.5, -0.3, 0.0, 0.7, 3.0):
        s = scenario_with(load_scenario(VALID_BASE), {"objects[1].a_km": a, "objects[1].e": e,
                                                       "objects[1].omega_deg": math.degrees(omega),
                                                       "objects[1].nu_deg": math.degrees(nu)})
        m = objects_at_epoch(s, np.random.default_rng(0)).mean_anomaly_rad(theta0)[1]
        assert m == pytest.approx(n * tof(nu), abs=1e-9)
        # the same orbit given by its Earth-fixed polar angle at the epoch: lon = nu + omega - theta0
        lon = math.degrees(nu + omega - theta0)
        s2 = scenario_with(s, {"objects[1].longitude_deg": lon})
        o = s2.objects[1]
        m2 = float(mean_anomaly_at_epoch(*o.anomaly, o.e, o.omega, theta0))
        assert math.remainder(m2 - n * tof(nu), 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


# --- the built-in scenarios ------------------------------------------------------------------


def _polar_cell(r, theta, edges, n_sectors, theta_start=0.0):
    ring = int(np.searchsorted(edges, r, side="right")) - 1
    sector = int(((theta - theta_start) % (2 * math.pi)) // (2 * math.pi / n_sectors))
    return ring * n_sectors + sector


def _in_for(sensor_xy, point_xy, range_km, half_angle_deg):
    """Independent range-angle-occlusion test (5.22, look angle from the local vertical)."""
    s, p = np.asarray(sensor_xy, float), np.asarray(point_xy, float)
    los = p - s
    dist = np.linalg.norm(los)
    zen = math.degrees(math.acos(np.dot(s, los) / (np.linalg.norm(s) * dist)))
    u = np.clip(-np.dot(s, los) / dist**2, 0.0, 1.0)  # closest approach of the segment to the centre
    blocked = np.linalg.norm(s + u * los) < R_EARTH - 1e-6
    return dist <= range_km and zen <= half_angle_deg and not blocked


def _xy(r, deg):
    return np.array([r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg))])


def test_sbss_paper_matches_seed_statements():
    s = load_scenario("sbss-paper")
    assert s.n_cells == 120 and (s.domain.ring_count, s.domain.n_sectors) == (10, 12)
    assert s.domain.r_min == R_EARTH and s.domain.r_max == pytest.approx(R_EARTH + 43629.0)
    assert s.simulation.duration == pytest.approx(2 * SIDEREAL_DAY) and s.simulation.step_s == 10.0  # chosen by measurement (docs/studies/sbss/)
    assert s.prior.probabilities == [0.7, 0.1, 0.2] and s.decision.gamma == 0.05
    assert s.decision.policy == "sequential" and s.belief.transition == "identity"
    kinds = [x.kind for x in s.sensors]
    assert kinds == ["space", "ground", "ground", "ground", "ground"] and [x.id for x in s.sensors] == [1, 2, 3, 4, 5]
    for x in s.sensors:
        np.testing.assert_array_equal(likelihood_matrix(x.likelihood), SEED_515)
        assert x.communication is None  # Gamma^c = Gamma
    v1 = s.sensors[0]
    assert v1.e > 0.1 and v1.perigee_km > R_EARTH and v1.apogee_km < s.domain.r_max
    assert [o.label for o in s.objects] == ["G", "F", "F", "F"]
    o1, o2, o3, o4 = s.objects
    for o in (o1, o2):
        assert o.a_km == pytest.approx(R_GEO, abs=0.01) and o.e == 0.0 and o.anomaly[0] == "longitude"
    for o in (o3, o4):
        assert abs(o.a_km - R_GEO) > 5000.0
    # the seed's cell numbers (10 rings x 12 sectors, from 1, ring fastest) -> ours
    def seed_cell(c):
        return ((c - 1) % 10) * 12 + (c - 1) // 10
    edges = s.domain.edges
    assert _polar_cell(o1.a_km, math.radians(o1.longitude_deg), edges, 12) == seed_cell(19) == 97
    assert _polar_cell(o2.a_km, math.radians(o2.longitude_deg), edges, 12) == seed_cell(59) == 101
    assert polar_grid(s.domain).cell_of(_xy(o1.a_km, o1.longitude_deg)[None])[0] == 97
    assert _polar_cell(o3.a_km, math.radians(o3.longitude_deg), edges, 12) == seed_cell(61) == 6
    # GEO objects and ground sensors are fixed in the Earth-fixed frame, so these hold for all t
    grounds = {x.id: x for x in s.sensors if x.kind == "ground"}
    def sees(sensor, o):
        pos = _xy(R_EARTH + sensor.altitude_km, sensor.longitude_deg)
        return _in_for(pos, _xy(o.a_km, o.longitude_deg), sensor.field_of_regard.range_km,
                       sensor.field_of_regard.half_angle_deg)
    assert sees(grounds[2], o1)
    assert not any(sees(g, o2) for g in grounds.values())


def _kepler_E(M, e):
    E = np.where(e > 0.8, np.pi, M)
    for _ in range(50):
        E = E - (E - e * np.sin(E) - M) / (1 - e * np.cos(E))
    return E


def _cell_centroid(edges, ring, n_sectors, sector):
    r0, r1 = edges[ring], edges[ring + 1]
    half = math.pi / n_sectors
    rc = 2 / 3 * (r1**3 - r0**3) / (r1**2 - r0**2) * math.sin(half) / half  # area centroid of the sector
    return _xy(rc, math.degrees((2 * sector + 1) * half))


def test_sbss_paper_space_sensor_timeline():
    """V1's field of regard first holds the centroid of seed cell 59 (O2's) at ~3 h 50 min and
    of seed cell 19 (O1's) at ~1 d 11 h 37 min (5.4.4); V1 never sees O1's cell before."""
    from astropy.time import Time

    s = load_scenario("sbss-paper")
    v1 = s.sensors[0]
    theta0 = Time(s.simulation.epoch, scale="utc").earth_rotation_angle(0.0).rad
    t = np.arange(s.n_steps) * s.simulation.step_s
    kind, M0 = v1.anomaly
    assert kind == "M"
    n = math.sqrt(MU_EARTH / v1.a_km**3)
    E = _kepler_E(M0 + n * t, v1.e)
    x = v1.a_km * (np.cos(E) - v1.e)
    y = v1.a_km * math.sqrt(1 - v1.e**2) * np.sin(E)
    ang = np.arctan2(y, x) + v1.omega - (theta0 + 2 * math.pi / SIDEREAL_DAY * t)  # fixed-frame polar angle
    r = np.hypot(x, y)
    pos = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=-1)
    fr = v1.field_of_regard
    c19 = _cell_centroid(s.domain.edges, 8, 12, 1)
    c59 = _cell_centroid(s.domain.edges, 8, 12, 5)

    def first(point):
        return next(tk for tk, p in zip(t, pos) if _in_for(p, point, fr.range_km, fr.half_angle_deg))

    assert abs(first(c59) - (3 * 3600 + 50 * 60)) <= 120
    assert abs(first(c19) - (86400 + 11 * 3600 + 37 * 60)) <= 120


def test_geo_belt():
    s = load_scenario("geo-belt")
    assert s.n_cells >= 3600
    assert sum(x.kind == "ground" for x in s.sensors) == 6 and sum(x.kind == "space" for x in s.sensors) == 3
    assert s.simulation.duration == pytest.approx(2 * SIDEREAL_DAY) and s.simulation.step_s == 60.0
    objs = objects_at_epoch(s, np.random.default_rng(0))
    r_lo, r_hi = objs.a_km * (1 - objs.e), objs.a_km * (1 + objs.e)
    geo = np.abs(objs.a_km - R_GEO) < 50.0
    assert geo.sum() >= 50
    # the GEO-ring prior override covers exactly the ring holding every GEO object
    ring = int(np.searchsorted(s.domain.edges, R_GEO)) - 1
    ring_cells = set(range(ring * s.domain.n_sectors, (ring + 1) * s.domain.n_sectors))
    assert set(s.prior.override[0].cells) == ring_cells
    assert np.all(r_lo >= s.domain.edges[ring]) and np.all(r_hi < s.domain.edges[ring + 1])


def test_leo_meo_mix_regimes():
    s = load_scenario("leo-meo-mix")
    objs = objects_at_epoch(s, np.random.default_rng(0))
    alt = objs.a_km - R_EARTH
    assert np.sum(alt < 2000.0) >= 10  # LEO
    assert np.sum((objs.a_km > 20000.0) & (objs.a_km < 35000.0)) >= 5  # MEO
    assert np.sum(np.abs(objs.a_km - R_GEO) < 1.0) >= 5  # GEO
    assert np.sum(objs.e > 0.5) >= 1  # HEO
    assert np.all(objs.a_km * (1 - objs.e) > R_EARTH)


def test_docs_examples_are_valid():
    """The TOML blocks of docs/scenario.md: the first is a whole scenario, the others fragments of one."""
    import re

    doc = (Path(__file__).resolve().parents[2] / "docs" / "scenario.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    assert len(blocks) == 4
    whole = parse_scenario(blocks[0])
    assert whole.n_cells == 24 and whole.sensors[0].display_name == "ground-1"
    grid_text = blocks[0].replace("[domain]\nn_rings = 4\nn_sectors = 6\n", "")
    s = parse_scenario(grid_text + blocks[1] + blocks[2])
    assert s.n_cells == 5 * 72 and s.n_objects == 41 and len(s.sensors) == 2
    with pytest.warns(ScenarioWarning, match=r"catalogs\[0\]: "):  # 2006 elements at a 2011 epoch: stale
        c = parse_scenario(blocks[0] + blocks[3])
    assert sorted(c.catalog_objects[0].ids.tolist()) == [24208, 25954, 26900, 28626]  # i <= 5 deg: 4 of the 5
    assert c.sensors[1].site_info.key == "socorro" and c.n_objects == 5


def test_completion_criterion_and_j_scope_reach_the_policy_and_the_recording_header():
    from ssa.sim.build import build_world

    s = scenario_with(load_scenario("sbss-paper"), {"decision.completion_entropy": 0.02,
                                                    "decision.j_scope": "field-of-regard"})
    world, run = build_world(s)
    assert world.policy.completion_entropy == 0.02 and world.policy.j_scope == "field-of-regard"
    assert "completion_entropy=0.02" in run.metadata["policy"]
    off, _ = build_world(load_scenario(Path(__file__).resolve().parents[1] / "data" / "scenario_small.toml"))
    assert off.policy.completion_entropy is None and off.policy.j_scope == "domain"
    for bad in ({"decision.completion_entropy": -0.1}, {"decision.completion_entropy": 1.2},
                {"decision.j_scope": "everywhere"}):
        with pytest.raises(InputError, match=next(iter(bad))):
            scenario_with(s, bad)


def _warned(overrides, base="leo-meo-mix"):
    """(the scenario, the ScenarioWarning messages that scenario_with emitted)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = scenario_with(load_scenario(base), overrides)
    return s, [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]


@pytest.mark.parametrize("key, value", [("look_horizon", "orbit"), ("process_noise", 1e-15), ("kappa", 0.5),
                                        ("track_evidence", False), ("epsilon_km", 50.0)])
def test_tracker_settings_with_tracking_off_are_warned_of(key, value):
    """A [tracking] setting that only the tracker reads changes nothing with tracking off: the
    user hears so (a warning naming the key), and with tracking on nothing is said."""
    s, said = _warned({f"tracking.{key}": value})
    assert any(f"tracking.{key}" in m and "tracking is off" in m and "no effect" in m for m in s.warnings)
    assert len(said) == 1 and f"tracking.{key}: set, but tracking is off" in said[0]
    assert f'after override tracking.{key}=' in said[0]
    on, said_on = _warned({f"tracking.{key}": value, "tracking.enabled": True})
    assert not [m for m in on.warnings if "tracking" in m] and not said_on


def test_settings_that_act_with_tracking_off_are_not_warned_of():
    """A budget works with tracking off (search looks only), and so does its allocation."""
    s, said = _warned({"tracking.looks_per_step": 2, "tracking.allocation": "round-robin"})
    assert not [m for m in s.warnings if "tracking" in m] and not said


def test_an_allocation_without_a_budget_and_a_measurement_without_tracking_are_warned_of():
    s, said = _warned({"tracking.allocation": "round-robin"})
    assert any(m.startswith("tracking.allocation: 'round-robin', but there is no budget") for m in s.warnings)
    assert len(said) == 1
    s, said = _warned({"sensors[0].measurement": {"range_sigma_km": 0.1, "bearing_sigma_deg": 0.01}})
    assert "sensors[0].measurement: set, but tracking is off (tracking.enabled = false): no effect" in s.warnings
    on, _ = _warned({"sensors[0].measurement": {"range_sigma_km": 0.1, "bearing_sigma_deg": 0.01},
                     "tracking.enabled": True})
    assert not [m for m in on.warnings if "measurement" in m]


def test_an_override_that_changes_nothing_questionable_warns_of_nothing():
    """scenario_with warns only of what its overrides made questionable, not again of the
    file's own warnings (parse_scenario's)."""
    _, said = _warned({"decision.gamma": 0.02})
    assert said == []


def _loaded_warnings(base, overrides):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = load_scenario(base, overrides)
    return s, [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]


def test_load_with_overrides_warns_only_of_the_scenario_that_results():
    """The file's warnings that an override settles are not given (geo-catalog's catalog
    warnings with its catalogs removed); those that remain come first and read as the file's,
    those the overrides add name them; the result equals scenario_with's."""
    _, plain = _loaded_warnings("geo-catalog", None)
    assert len(plain) >= 2 and all(m.startswith("scenario builtin:geo-catalog: catalogs[0]:") for m in plain)
    s, said = _loaded_warnings("geo-catalog", {"catalogs": []})
    assert said == [] and s.warnings == [] and s.overrides == {"catalogs": []}
    lowered = {"sensors[0].likelihood.beta_diag": [0.45, 0.8, 0.9]}
    s, said = _loaded_warnings("geo-catalog", lowered)
    assert said[:len(plain)] == plain and len(said) == len(plain) + 1
    assert said[-1].startswith("scenario builtin:geo-catalog after override sensors[0].likelihood.beta_diag=")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert s == scenario_with(load_scenario("geo-catalog"), lowered)


def test_a_sensor_changing_kind_is_judged_by_what_the_file_wrote():
    """sbss-paper's V1 is a space sensor; made a ground sensor by an override, the problems
    named are the orbital elements the file gives it, not its kind's filled-in defaults
    (min_perigee_alt_km was listed, a key the file never wrote); and a ground sensor made a
    space sensor with an orbit is valid (its default altitude_km no longer stands in the way)."""
    with pytest.raises(ScenarioError) as info:
        scenario_with(load_scenario("sbss-paper"), {"sensors[0].kind": "ground"})
    paths = sorted(p.path for p in info.value.problems)
    assert paths == sorted(f"sensors[0].{k}" for k in ("a_km", "e", "omega_deg", "M_deg")), paths
    s = scenario_with(load_scenario("sbss-paper"), {"sensors[2].kind": "space", "sensors[2].a_km": 8000.0})
    assert s.sensors[2].kind == "space" and s.sensors[2].a_km == 8000.0 and s.sensors[2].name == "V3-ground"


def test_sequential_only_settings_under_fixed_sample_are_warned_of_and_described():
    """completion_entropy and j_scope act on the sequential rule only: under fixed-sample
    they change nothing, and the user hears so; describe shows the samples a cell."""
    from ssa.scenario import describe

    s, said = _warned({"decision.policy": "fixed-sample", "decision.samples": 3}, base="sbss-paper")
    assert len(said) == 1 and ("decision.completion_entropy: set, but decision.policy is 'fixed-sample' (it acts "
                               "on the sequential rule only): no effect") in said[0]
    assert "policy:   fixed-sample, 3 samples a cell, gamma 0.05," in describe(s)
    _, said = _warned({"decision.policy": "fixed-sample", "decision.j_scope": "field-of-regard"}, base="geo-belt")
    assert len(said) == 1 and said[0].endswith("decision.j_scope: set, but decision.policy is 'fixed-sample' (it "
                                               "acts on the sequential rule only): no effect")
    s, said = _warned({}, base="sbss-paper")
    assert not said and "policy:   sequential, gamma 0.05, completion entropy 0.02 nats," in describe(s)


def test_a_communication_key_alone_changes_the_region_the_sensor_has():
    """V1 of sbss-paper gives no communication table: its region is its field of regard
    (19,525 km, 180 deg). An override of communication.range_km changes the range of that
    region (it was refused: 'half_angle_deg: missing required field'), so a sweep of the
    communication range works as a user writes it; a whole table replaces the region."""
    base = load_scenario("sbss-paper")
    assert base.sensors[0].communication is None
    s = scenario_with(base, {"sensors[0].communication.range_km": 45000.0})
    c, f = s.sensors[0].communication, s.sensors[0].field_of_regard
    assert (c.range_km, c.half_angle_deg) == (45000.0, f.half_angle_deg) and f.range_km == 19525.0
    with pytest.raises(ScenarioError, match="half_angle_deg: missing required field"):
        scenario_with(base, {"sensors[0].communication": {"range_km": 45000.0}})
