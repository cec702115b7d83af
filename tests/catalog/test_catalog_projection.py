"""The projection into the plane: exact at the epoch, bounded drift against SGP4, scenario-ready output."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from astropy.time import Time

from orbits.earth import earth_angle_at_epoch
from orbits.population import OrbitPopulation
from ssa.catalog import (
    CatalogError,
    CatalogFilter,
    CatalogSource,
    CatalogWarning,
    ClassRule,
    concatenate,
    load_catalog_objects,
    objects_from_catalog,
    project,
    regime_of,
)
from ssa.catalog.accuracy import projection_error
from ssa.catalog.projection import teme_states, teme_to_itrs
from tests.catalog.conftest import EPOCH

#: documented bound (docs/catalog.md): over 24 h, |longitude error| <= 2 tan^2(i/2) + this [deg]
GEO_DRIFT_ALLOWANCE_DEG = 0.05


def _quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CatalogWarning)
        return fn(*a, **k)


def test_planar_object_matches_sgp4_at_the_epoch(catalog):
    proj = project(catalog.satrecs, EPOCH)
    ok = proj.ok
    assert ok.sum() == 21
    assert proj.theta_e0 == earth_angle_at_epoch(EPOCH)
    pop = OrbitPopulation(proj.a_km[ok], proj.e[ok], proj.omega_rad[ok], proj.M0_rad[ok], min_perigee_alt=0.0)
    r, v = pop.propagate(0.0)
    lon = np.mod(np.arctan2(r[:, 1], r[:, 0]) - proj.theta_e0, 2 * np.pi)
    d = np.angle(np.exp(1j * (lon - proj.longitude_rad[ok])))
    assert np.max(np.abs(d)) < 1e-9
    np.testing.assert_allclose(np.hypot(r[:, 0], r[:, 1]), proj.radius_km[ok], rtol=1e-12)
    # radial speed matches SGP4's
    _, r3, v3 = teme_states([s for s, k in zip(catalog.satrecs, ok) if k], *_jd(EPOCH))
    rdot_sgp4 = np.einsum("ij,ij->i", r3[:, 0], v3[:, 0]) / np.linalg.norm(r3[:, 0], axis=1)
    rdot_plane = np.einsum("ij,ij->i", r, v) / np.hypot(r[:, 0], r[:, 1])
    np.testing.assert_allclose(rdot_plane, rdot_sgp4, atol=1e-9)


def _jd(t):
    return np.atleast_1d(t.utc.jd1), np.atleast_1d(t.utc.jd2)


def test_longitude_from_astropy_itrs(geo):
    """The longitude is the ITRS one: checked against a direct astropy TEME -> ITRS transform."""
    import astropy.units as u
    from astropy.coordinates import ITRS, TEME, CartesianRepresentation
    from astropy.utils import iers

    proj = project(geo.satrecs, EPOCH)
    _, r, _ = teme_states(geo.satrecs, *_jd(EPOCH))
    with iers.conf.set_temp("auto_download", False):
        c = TEME(CartesianRepresentation(r[:, 0].T * u.km), obstime=EPOCH).transform_to(ITRS(obstime=EPOCH))
    lon = np.mod(np.arctan2(c.cartesian.y.value, c.cartesian.x.value), 2 * np.pi)
    np.testing.assert_allclose(proj.longitude_rad, lon, atol=1e-12)
    np.testing.assert_allclose(teme_to_itrs(r, EPOCH)[:, 0], c.cartesian.xyz.value.T, atol=1e-9)


@pytest.mark.parametrize("epoch", [EPOCH, None], ids=["2006-06-26", "own-epochs"])
def test_geo_longitude_error_24h_under_the_documented_bound(geo, epoch):
    res = projection_error(geo.satrecs, epoch, horizons_days=(1.0,), step_s=600.0)
    assert res.ok.all() and len(res.ids) == 5
    bound = np.degrees(2 * np.tan(np.radians(res.inclination_deg) / 2) ** 2) + GEO_DRIFT_ALLOWANCE_DEG
    err = res.lon_err_deg[1.0]
    assert np.all(err <= bound), list(zip(res.ids, err, bound))
    # the near-equatorial ones (i < 2 deg) hold 0.03 deg
    assert np.all(err[res.inclination_deg < 2.0] < 0.03)


def test_geo_cells_on_the_sbss_grid(geo):
    from ssa.core.grid import PolarGrid
    from ssa.scenario import load_scenario

    domain = load_scenario("sbss-paper").domain  # 10 rings x 12 sectors, surface to 50,007 km
    grid = PolarGrid(domain.edges, domain.n_sectors, theta_start=domain.theta_start)
    assert grid.n_cells == 120
    res = projection_error(geo.satrecs, EPOCH, horizons_days=(1.0, 7.0), step_s=600.0, grid=grid)
    assert res.cell_sphere_differs[1.0].sum() == 0
    assert res.cell_sphere_differs[7.0].sum() <= 1  # 14128 (i = 11.5 deg) grazes a sector edge
    assert res.cell_sphere_fraction[7.0].mean() < 0.01


def test_regimes_and_thresholds(catalog):
    reg = dict(zip(catalog.norad_ids.tolist(), catalog.regimes))
    assert {k for k, r in reg.items() if r == "geo"} == {14128, 24208, 25954, 26900, 28626}
    assert reg[9880] == "heo" and reg[28129] == "meo" and reg[6251] == "leo" and reg[20413] == "heo"
    n = 1440.0 / np.array([127.9, 128.0, 1299.9, 1300.0, 1600.0, 1600.1, 1436.0, 1436.0, 700.0])
    e = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.25, 0.3])
    assert regime_of(n, e).tolist() == ["leo", "meo", "meo", "geo", "geo", "heo", "heo", "heo", "heo"]


def test_filters(catalog):
    assert len(catalog.select(CatalogFilter(regimes=("geo",), max_inclination_deg=5.0))) == 4
    assert catalog.select(CatalogFilter(name="molniya")).names == ["MOLNIYA 2-14", "MOLNIYA 1-36", "MOLNIYA 1-83"]
    assert catalog.select(CatalogFilter(norad_ids=(28626, 5))).norad_ids.tolist() == [5, 28626]
    assert len(catalog.select(CatalogFilter(regimes="heo"))) == 12
    for bad in (dict(regimes=("gso",)), dict(max_inclination_deg=-1), dict(name="(")):
        with pytest.raises(ValueError):
            CatalogFilter(**bad)


def test_class_rule(catalog):
    names = ["COSMOS 1024 DEB", "SL-6 R/B(2)", "ITALSAT 2", "ariane 44l+ r/b"]
    assert ClassRule().labels(names).tolist() == [1, 1, 2, 1]  # DEB, R/B -> F, default G
    assert ClassRule(default="F", patterns=(("ITALSAT", "G"),)).labels(names).tolist() == [1, 1, 2, 1]
    assert ClassRule(default=2, patterns={"^SL-": "F"}).labels(names).tolist() == [2, 1, 2, 2]
    with pytest.raises(ValueError, match="label"):
        ClassRule(default="X")
    with pytest.raises(ValueError, match="label pattern"):
        ClassRule(patterns=(("[", "F"),))
    from ssa.core.labels import LABEL_CODES

    assert LABEL_CODES == {"F": 1, "G": 2}  # the scenario and recording codes (docs/design.md)


def test_output_is_what_build_world_needs(tle_path):
    objs = _quiet(load_catalog_objects, CatalogSource(str(tle_path)), EPOCH)
    assert objs.ids.dtype == np.int64 and len(np.unique(objs.ids)) == len(objs)
    assert set(objs.labels.tolist()) <= {1, 2}
    # build_world: OrbitPopulation(a, e, omega, M0) with the default min_perigee_alt = 0
    pop = OrbitPopulation(objs.a_km, objs.e, objs.omega_rad, objs.M0_rad)
    assert len(pop) == len(objs)
    # another Earth angle keeps every object at its Earth-fixed longitude
    th = objs.theta_e0 + 0.3
    r, _ = objs.population(th).propagate(0.0)
    lon = np.mod(np.arctan2(r[:, 1], r[:, 0]) - th, 2 * np.pi)
    assert np.max(np.abs(np.angle(np.exp(1j * (lon - objs.longitude_rad))))) < 1e-9
    # the scenario's "longitude" anomaly (nu = longitude + theta_E0 - omega) gives back M0
    from orbits.elements import true_to_mean

    M = true_to_mean(objs.longitude_rad + objs.theta_e0 - objs.omega_rad, objs.e)
    assert np.max(np.abs(np.angle(np.exp(1j * (M - objs.M0_rad))))) < 1e-9


def test_rejections_and_warnings(tle_path):
    with pytest.warns(CatalogWarning) as record:
        objs = load_catalog_objects(CatalogSource(str(tle_path)), EPOCH)
    text = "\n".join(str(w.message) for w in record)
    left = {p.norad_id: p.message for p in objs.rejected}
    assert "retrograde" in left[23333] and "retrograde" in left[28057]
    assert "implausible SGP4 state" in left[29141]
    assert "SGP4 fails at the epoch" in left[22312]
    assert "18 of 21 object(s) are inclined enough that the planar model fits them poorly" in text
    assert "26975 COSMOS 1024 DEB: i = 68.47 deg, longitude off by up to 53.1 deg" in text  # the worst first
    k = objs.ids.tolist().index(14128)
    assert math.degrees(objs.longitude_error_bound_rad[k]) == pytest.approx(1.1535, abs=1e-3)
    assert objs.out_of_plane_km[k] == pytest.approx(42164 * math.sin(math.radians(11.46)), rel=0.01)
    assert "more than 30 days from the epoch" in text and "25954 (+868 d)" in text
    refuse = CatalogSource(str(tle_path), on_error="refuse")
    with pytest.raises(CatalogError, match="refused"):
        _quiet(load_catalog_objects, refuse, EPOCH)
    geo = CatalogSource(str(tle_path), on_error="refuse", filter=CatalogFilter(regimes=("geo",)))
    assert len(_quiet(load_catalog_objects, geo, EPOCH)) == 5


def test_epoch_beyond_the_iers_tables_warns(geo):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ERFA: "dubious year" past its leap-second table
        t = Time("2045-01-01T00:00:00", scale="utc")
    with pytest.warns(CatalogWarning) as record:
        objs = objects_from_catalog(geo, t)
    assert len(objs) >= 1
    assert any("IERS" in str(w.message) for w in record)


def test_empty_selection_and_concatenate(tle_path):
    none = _quiet(load_catalog_objects, CatalogSource(str(tle_path), filter=CatalogFilter(norad_ids=(1,))), EPOCH)
    assert len(none) == 0
    geo = _quiet(load_catalog_objects, CatalogSource(str(tle_path), filter=CatalogFilter(regimes=("geo",))), EPOCH)
    heo = _quiet(load_catalog_objects, CatalogSource(str(tle_path), filter=CatalogFilter(regimes=("heo",))), EPOCH)
    both = concatenate([geo, none, heo])
    assert len(both) == len(geo) + len(heo)
    with pytest.raises(CatalogError, match="more than one catalog source"):
        concatenate([geo, geo])


def test_site_lookup():
    from ssa.catalog import load_sites, site

    sites = load_sites()
    assert {s.key for s in sites} >= {"socorro", "maui", "diego-garcia"}
    for s in sites:
        assert s.source and -180 <= s.longitude_deg <= 180 and -90 <= s.latitude_deg <= 90
        assert 0 <= s.longitude_rad < 2 * math.pi
    assert site("Socorro").longitude_deg == pytest.approx(-106.6599)
    assert site("GEODSS_Maui") is site("maui")
    assert site("diego garcia").latitude_deg == pytest.approx(-7.41173)
    with pytest.raises(CatalogError, match="did you mean 'socorro'") as exc:
        site("socoro")
    assert "known sites: socorro, maui" in str(exc.value)
    with pytest.raises(CatalogError, match="no such site"):
        site("atlantis")


def test_site_file_errors(tmp_path):
    from ssa.catalog import site

    p = tmp_path / "s.toml"
    p.write_text('[[site]]\nkey = "a"\nname = "A"\nlongitude_deg = 400.0\nlatitude_deg = 0.0\nsource = "x"\n')
    with pytest.raises(CatalogError, match="longitude_deg"):
        site("a", path=p)
    p.write_text('[[site]]\nkey = "a"\nname = "A"\nlongitude_deg = 10.0\nlatitude_deg = 0.0\n')
    with pytest.raises(CatalogError, match="missing 'source'"):
        site("a", path=p)


def test_catalog_package_imports_only_its_layer():
    """ssa.catalog may import orbits, numpy, scipy, astropy, sgp4, ssa.errors, the label
    codes of ssa.core and the data package ssa.data (a leaf: it imports nothing of ssa) only
    (and the stdlib)."""
    import ast
    import sys
    from pathlib import Path

    import ssa.catalog

    third = {"orbits", "numpy", "scipy", "astropy", "sgp4"}
    root = Path(ssa.catalog.__file__).parent
    seen = set()
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                seen.add(top)
                ok = (top in third or top in sys.stdlib_module_names or top == "__future__"
                      or name in ("ssa.errors", "ssa.core.labels", "ssa.catalog", "ssa.data") or name.startswith("ssa.catalog."))
                assert ok, f"{path.name} imports {name}"
    assert {"sgp4", "astropy", "numpy", "orbits"} <= seen


def test_project_wants_a_time(geo):
    with pytest.raises(ValueError, match="astropy.time.Time"):
        project(geo.satrecs, "2006-06-26")


@pytest.mark.parametrize("argv, words", [
    (["--step", "inf"], "--step: inf; expected a sample step in [1, 86400] s"),
    (["--step", "1e-9"], "--step: 1e-09; expected a sample step"),
    (["--step", "nan"], "--step: nan;"),
    (["--days", "1e7"], "--days: 10000000.0; expected horizons in (0, 3660] days"),
    (["--days", "1", "0"], "--days: 0.0;"),
    (["--days", "365", "--step", "60"], "samples per object; expected at most 200000"),
])
def test_catalog_accuracy_refuses_a_sampling_it_cannot_hold(argv, words):
    """Before, --step inf was a traceback and --step 1e-9 or --days 1e7 filled the memory."""
    from tests.mutants import run_cli

    tle = Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle"
    code, _out, err = run_cli(["catalog", "accuracy", str(tle), "--regime", "geo", *argv])
    assert code == 2 and err.startswith("ssa-sim: error: ") and words in err, err


def test_projection_error_checks_its_sampling():
    with pytest.raises(ValueError, match=r"^step_s: 0.5; expected"):
        projection_error([], horizons_days=(1.0,), step_s=0.5)
    with pytest.raises(ValueError, match=r"^horizons_days: "):
        projection_error([], horizons_days=(), step_s=600.0)


@pytest.mark.parametrize("epoch, words", [
    ("garbage", "--epoch: 'garbage'; expected an ISO 8601 UTC date-time such as \"2011-03-20T00:00:00\""),
    ("2006-13-40T00:00:00", "--epoch: '2006-13-40T00:00:00'; expected an ISO 8601"),
    ("1900-01-01T00:00:00", "--epoch: '1900-01-01T00:00:00'; expected an epoch from 1970-01-01 to "
     "2262-04-11T23:47:16.854775 UTC"),
])
def test_catalog_epoch_errors_are_one_line(epoch, words):
    from tests.mutants import run_cli

    tle = Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle"
    code, _out, err = run_cli(["catalog", "inspect", str(tle), "--epoch", epoch])
    assert code == 2 and err.startswith(f"ssa-sim: error: {words}") and err.count("\n") == 1, err


def test_a_far_epoch_prints_only_ssa_sim_lines():
    """ERFA's "dubious year" (beyond its leap-second table) is not a raw Python warning on stderr."""
    from tests.mutants import run_cli

    tle = Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle"
    for cmd in (["inspect"], ["accuracy", "--regime", "geo", "--days", "1"]):
        code, _out, err = run_cli(["catalog", *cmd[:1], str(tle), *cmd[1:], "--epoch", "2200-01-01T00:00:00"])
        assert code == 0 and all(line.startswith("ssa-sim: ") for line in err.splitlines()), err


def test_a_relative_catalog_path_falls_back_to_the_data_package(tmp_path, monkeypatch):
    """docs/catalog.md's command, from any directory: catalogs/sgp4-ver.tle is the installed copy."""
    from tests.mutants import run_cli

    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(["catalog", "accuracy", "catalogs/sgp4-ver.tle", "--regime", "geo", "--days", "1"])
    assert code == 0 and "sgp4-ver.tle, 5 object(s)" in out, err
    code, _out, err = run_cli(["catalog", "inspect", "catalogs/none.tle"])
    assert code == 2 and "no such catalog file" in err


def test_the_library_reader_falls_back_to_the_data_package_too(tmp_path, monkeypatch):
    from ssa.catalog import read_catalog

    installed = read_catalog(Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle", warn=False)
    monkeypatch.chdir(tmp_path)
    found = read_catalog("catalogs/sgp4-ver.tle", warn=False)
    assert [e.norad_id for e in found.entries] == [e.norad_id for e in installed.entries] and found.entries
    (tmp_path / "catalogs").mkdir()  # a file of the user's own, where the path names it, comes first
    data = (Path(__file__).resolve().parents[2] / "data" / "catalogs" / "sgp4-ver.tle").read_text()
    (tmp_path / "catalogs" / "sgp4-ver.tle").write_text("\n".join(data.splitlines()[:3]) + "\n")  # object 5 alone
    assert [e.norad_id for e in read_catalog("catalogs/sgp4-ver.tle", warn=False).entries] == [5]
