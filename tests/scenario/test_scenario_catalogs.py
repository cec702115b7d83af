"""``[[catalogs]]`` and ground sensors by ``site``: the schema, its errors, paths, warnings, site lookup."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from tests.bad_scenarios import VALID_BASE
from ssa.catalog import FORMATS, REGIMES
from ssa.scenario import ScenarioError, ScenarioWarning, describe, load_scenario, parse_scenario, scenario_with
from ssa.scenario.catalogs import FORMAT_NAMES, REGIME_NAMES

REPO = Path(__file__).resolve().parents[2]
TLE = REPO / "data" / "catalogs" / "sgp4-ver.tle"
BASE = VALID_BASE.read_text(encoding="utf-8").replace("2011-03-20T00:00:00", "2006-06-26T00:00:00")
GEO_IDS = [14128, 24208, 25954, 26900, 28626]


def with_catalog(body: str = 'regime = "geo"', path: str = str(TLE), text: str = BASE) -> str:
    return text + f'\n[[catalogs]]\npath = "{path}"\n{body}\n'


def parse(text: str, source: str = "<string>"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return parse_scenario(text, source=source)


def problems(text: str, source: str = "<string>") -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse(text, source)
    return [str(p) for p in info.value.problems]


def test_names_agree_with_the_catalog_package():
    assert set(REGIME_NAMES) == set(REGIMES) and set(FORMAT_NAMES) == set(FORMATS)


def test_geo_catalog_objects_at_the_epoch():
    s = parse(with_catalog())
    (objs,) = s.catalog_objects
    assert sorted(objs.ids.tolist()) == GEO_IDS
    assert s.n_catalog_objects == 5 and s.n_objects == 2 + 5 + 5
    assert s.catalogs[0].path == str(TLE) and s.catalogs[0].regimes == ("geo",)
    assert objs.labels.tolist() == [2] * 5  # default label G, no pattern
    assert "12 (2 listed, 5 drawn from 1 population(s), 5 from 1 catalog source(s))" in describe(s)
    warned = [w for w in s.warnings if w.startswith("catalogs[0]: ")]
    assert any("fits them poorly" in w and "14128" in w for w in warned)
    assert any("more than 30 days" in w and "25954" in w for w in warned)


def test_catalog_warnings_are_scenario_warnings():
    with pytest.warns(ScenarioWarning, match=r"catalogs\[0\]: .*planar model fits them poorly"):
        parse_scenario(with_catalog())


def test_filters_and_class_rule():
    s = parse(with_catalog('norad_ids = [28626, 26900, 25954]\nmax_inclination_deg = 1.0\n'
                           'labels = [{ pattern = "intelsat", label = "F" }, { pattern = "XM", label = 2 }]\n'
                           'default_label = "F"'))
    (objs,) = s.catalog_objects
    labels = dict(zip(objs.ids.tolist(), objs.labels.tolist()))
    assert labels == {25954: 1, 26900: 1, 28626: 2}  # the first matching pattern, else the default
    s = parse(with_catalog('regime = "geo"\nmax_inclination_deg = 1.0'))  # the element set's inclination
    assert sorted(s.catalog_objects[0].ids.tolist()) == [25954, 26900, 28626]
    s = parse(with_catalog('regime = ["geo", "HEO"]\nname = "^(XM|AMC)"'))
    assert sorted(s.catalog_objects[0].ids.tolist()) == [25954, 28626] and s.catalogs[0].regime == ["geo", "heo"]


def test_empty_selection_is_a_warning():
    s = parse(with_catalog('regime = "geo"\nname = "no such satellite"'))
    assert s.n_catalog_objects == 0
    assert any("no object of" in w and "passes the filter" in w for w in s.warnings)


@pytest.mark.parametrize("body,expected", [
    ('regime = "gso"', "catalogs[0].regime: expected one of geo, meo, leo, heo"),
    ('regime = ["geo", "xeo"]', "catalogs[0].regime[1]: expected one of"),
    ('regime = []', "catalogs[0].regime: expected a regime or a non-empty list"),
    ('labels = [{ pattern = "DEB", label = "X" }]', "catalogs[0].labels[0].label: expected one of 'F' or 'G'"),
    ('labels = [{ pattern = "(", label = "F" }]', "catalogs[0].labels[0].pattern: not a valid regular expression"),
    ('labels = [{ pattern = "DEB" }]', "catalogs[0].labels[0].label: missing required field"),
    ('labels = [{ pattern = "", label = "F" }]', "catalogs[0].labels[0].pattern: expected a non-empty text"),
    ('default_label = "debris"', "catalogs[0].default_label: expected one of 'F' or 'G'"),
    ('name = "[unclosed"', "catalogs[0].name: not a valid regular expression"),
    ('norad_ids = []', "catalogs[0].norad_ids: expected at least 1 item"),
    ('norad_ids = [5, -1]', "catalogs[0].norad_ids[1]: expected a catalog number"),
    ('max_inclination_deg = 200.0', "catalogs[0].max_inclination_deg: expected a value <= 180"),
    ('format = "3le"', "catalogs[0].format: expected one of tle, xml, kvn, json, csv"),
    ('on_error = "ignore"', "catalogs[0].on_error: expected 'skip'"),
    ('regmie = "geo"', "catalogs[0].regmie: unknown key (did you mean 'regime'?)"),
])
def test_field_errors_name_the_path(body, expected):
    found = problems(with_catalog(body))
    assert any(expected in p for p in found), found


def test_an_empty_path_is_named_in_plain_words():
    found = problems(with_catalog(path=""))
    assert "catalogs[0].path: expected a non-empty text (got '')" in found, found


def test_path_relative_to_the_scenario_file_then_the_data_package(tmp_path):
    (tmp_path / "cat").mkdir()
    shutil.copy(TLE, tmp_path / "cat" / "geo.txt")
    scenario = tmp_path / "mine.toml"
    scenario.write_text(with_catalog(path="cat/geo.txt"))
    s = _load(scenario)
    assert s.catalogs[0].path == str(tmp_path / "cat" / "geo.txt")
    assert s.n_catalog_objects == 5
    # not next to the file: the installed data package (a copy of a built-in keeps working)
    scenario.write_text(with_catalog(path="catalogs/sgp4-ver.tle"))
    assert _load(scenario).catalogs[0].path == str(TLE)
    scenario.write_text(with_catalog(path="cat/missing.tle"))
    with pytest.raises(ScenarioError) as info:
        _load(scenario)
    (p,) = info.value.problems
    assert p.path == "catalogs[0].path" and "no such catalog file" in p.message
    assert str(tmp_path / "cat" / "missing.tle") in p.message and p.value == "'cat/missing.tle'"


def _load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return load_scenario(path)


def test_round_trip_and_overrides():
    s = parse(with_catalog('regime = "geo"\nlabels = [{ pattern = "ITALSAT", label = "F" }]'))
    back = parse(s.to_toml())
    assert back == s and back.catalog_objects[0].ids.tolist() == s.catalog_objects[0].ids.tolist()
    t = scenario_with(s, {"catalogs[0].norad_ids": [28626]})
    assert t.catalog_objects[0].ids.tolist() == [28626] and t.n_objects == 2 + 5 + 1
    with pytest.raises(ScenarioError, match=r"catalogs\[0\]\.regime: expected one of"):
        scenario_with(s, {"catalogs[0].regime": "nowhere"})


def test_catalog_errors_are_problems_at_the_path(tmp_path):
    empty = tmp_path / "empty.tle"
    empty.write_text("")
    (p,) = [q for q in problems(with_catalog(path=str(empty)))]
    assert p.startswith("catalogs[0].path: ") and "empty" in p
    lines = TLE.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("1 28626"))
    lines[k] = lines[k][:-1] + str((int(lines[k][-1]) + 1) % 10)  # a wrong checksum
    damaged = tmp_path / "damaged.tle"
    damaged.write_text("\n".join(lines) + "\n")
    (p,) = problems(with_catalog('regime = "geo"\non_error = "refuse"', path=str(damaged)))
    assert p.startswith("catalogs[0].path: ") and "checksum" in p
    s = parse(with_catalog('regime = "geo"', path=str(damaged)))  # skip: left out, with a warning
    assert sorted(s.catalog_objects[0].ids.tolist()) == [14128, 24208, 25954, 26900]
    assert any(w.startswith("catalogs[0]: ") and "checksum" in w for w in s.warnings)


def test_catalog_ids_must_not_clash():
    text = BASE.replace("[[objects]]\nid = 1\n", "[[objects]]\nid = 28626\n", 1)
    (p,) = problems(with_catalog(text=text))
    assert p.startswith("catalogs[0]: catalog number 28626 (XM-3) is also the id of objects[0].id")
    text = BASE.replace("count = 5\nid_start = 100", "count = 5\nid_start = 25950")
    (p,) = problems(with_catalog(text=text))
    assert "catalogs[0]: catalog number 25954 (AMC-4) falls in the ids 25950..25954 of populations[0]" in p
    (p,) = problems(with_catalog(text=with_catalog('name = "XM"')))
    assert p.startswith("catalogs[1]: catalog number 28626 (XM-3) also comes from catalogs[0]")


def test_validation_reads_the_file_once_per_epoch(tmp_path, monkeypatch):
    import ssa.catalog

    calls = []
    real = ssa.catalog.load_catalog_objects
    monkeypatch.setattr(ssa.catalog, "load_catalog_objects", lambda *a, **k: calls.append(1) or real(*a, **k))
    copy = tmp_path / "geo.tle"
    shutil.copy(TLE, copy)
    s = parse(with_catalog(path=str(copy)))
    scenario_with(s, {"simulation.seed": 3})
    scenario_with(s, {"decision.gamma": 0.02})
    assert len(calls) == 1
    scenario_with(s, {"simulation.epoch": "2006-06-27T00:00:00"})
    assert len(calls) == 2


# --- ground sensors by site ----------------------------------------------------------------------

GROUND = 'name = "ground-2"\nkind = "ground"\nlongitude_deg = 45.0'


def with_site(placement: str) -> str:
    assert GROUND in BASE
    return BASE.replace(GROUND, 'name = "ground-2"\nkind = "ground"\n' + placement)


def test_ground_sensor_at_a_site():
    s = parse(with_site('site = "socorro"'))
    g = s.sensors[1]
    assert g.site == "socorro" and g.longitude_deg is None
    assert g.longitude == pytest.approx(math.radians(-106.6599)) and g.altitude_km == 0.0
    assert g.site_info.name.startswith("GEODSS Socorro") and g.east_longitude_deg == -106.6599
    maui = parse(with_site('site = "AMOS"')).sensors[1]  # an alias, any case
    assert maui.altitude_km == 3.06 and maui.site_info.key == "maui"
    assert parse(with_site('site = "maui"\naltitude_km = 0.5')).sensors[1].altitude_km == 0.5
    assert parse(s.to_toml()) == s


@pytest.mark.parametrize("placement,expected", [
    ('site = "socoro"', "sensors[1].site: no such site; did you mean 'socorro'"),
    ('site = "atlantis"', "sensors[1].site: no such site (known sites: socorro, maui"),
    ('site = "maui"\nlongitude_deg = 10.0', "sensors[1].site: give either longitude_deg or site, not both"),
    ('altitude_km = 1.0', "sensors[1].longitude_deg: missing: give longitude_deg (Earth-fixed) or site"),
    ('site = 5', "sensors[1].site: expected a string"),
])
def test_site_errors(placement, expected):
    found = problems(with_site(placement))
    assert any(expected in p for p in found), found


def test_site_and_longitude_override_each_other():
    s = parse(with_site('site = "maui"'))
    t = scenario_with(s, {"sensors[1].longitude_deg": 12.0})
    assert t.sensors[1].site is None and t.sensors[1].longitude == pytest.approx(math.radians(12.0))
    u = scenario_with(t, {"sensors[1].site": "diego-garcia"})
    assert u.sensors[1].longitude_deg is None and u.sensors[1].east_longitude_deg == pytest.approx(72.45222)


def test_plain_scenarios_do_not_import_the_catalog_package():
    code = ("import sys; from ssa.scenario import load_scenario; load_scenario('sbss-paper'); "
            "print('ssa.catalog' in sys.modules, 'sgp4' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True).stdout
    assert out.split() == ["False", "False"]


def test_the_catalog_doc_snippet_is_a_valid_scenario_part(tmp_path):
    """docs/catalog.md, "Your own catalog in a scenario": its TOML, completed with a name and a
    grid, validates next to a file called geo.txt (the test catalog stands in for CelesTrak's)."""
    import re

    doc = (REPO / "docs" / "catalog.md").read_text()
    part = doc.split("## Your own catalog in a scenario", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```toml\n(.*?)```", part, flags=re.S)
    shutil.copy(TLE, tmp_path / "geo.txt")
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\n[domain]\nn_rings = 36\nn_sectors = 100\n'
                 + block.replace("2025-01-01T00:00:00", "2006-06-26T00:00:00"))
    s = _load(f)
    assert sorted(s.catalog_objects[0].ids.tolist()) == [24208, 25954, 26900, 28626]
    assert s.sensors[0].site_info.key == "socorro"
