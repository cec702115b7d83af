"""Earth rotation, frames, ground sites, and the GEO fixed-point property."""

import datetime as _dt
import subprocess
import sys

import astropy.units as u
import numpy as np
import pytest
from astropy.time import Time
from astropy.utils import iers

from orbits.constants import MU_EARTH, OMEGA_EARTH, R_EARTH, R_GEO, SIDEREAL_DAY
from orbits.earth import (
    earth_angle,
    earth_angle_at_epoch,
    fixed_to_inertial,
    from_polar,
    inertial_to_fixed,
    rotate,
    to_polar,
)
from orbits.ground import GroundSites
from orbits.population import OrbitPopulation

TWO_PI = 2 * np.pi


def era_iau(jd_ut1):
    """IAU 2000 Earth rotation angle, 2 pi (0.7790572732640 + 1.00273781191135448 Du)."""
    du = jd_ut1 - 2451545.0
    return TWO_PI * np.mod(0.7790572732640 + 0.00273781191135448 * du + np.mod(jd_ut1, 1.0), 1.0)


def angdiff(a, b):
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


# ------------------------------------------------------------------ Earth angle
def test_earth_angle():
    assert earth_angle(0.0) == 0.0
    assert earth_angle(SIDEREAL_DAY) == pytest.approx(0.0, abs=1e-12) or earth_angle(SIDEREAL_DAY) == pytest.approx(TWO_PI)
    assert earth_angle(SIDEREAL_DAY / 4, theta0=1.0) == pytest.approx(1.0 + np.pi / 2, abs=1e-12)
    t = np.linspace(-1e6, 1e6, 1001)
    th = earth_angle(t, 0.3)
    assert th.shape == t.shape and np.all((th >= 0) & (th < TWO_PI))
    assert np.max(angdiff(th, 0.3 + OMEGA_EARTH * t)) < 1e-9
    assert earth_angle(1 * u.h) == pytest.approx(OMEGA_EARTH * 3600.0)


def test_earth_angle_at_epoch_matches_iau_formula():
    assert earth_angle_at_epoch(Time(2451545.0, format="jd", scale="ut1")) == pytest.approx(TWO_PI * 0.7790572732640, abs=1e-9)
    jd = np.array([2451545.0, 2455197.5, 2460000.25, 2460310.8])
    got = earth_angle_at_epoch(Time(jd, format="jd", scale="ut1"))
    assert got.shape == (4,) and np.all((got >= 0) & (got < TWO_PI))
    assert np.max(angdiff(got, era_iau(jd))) < 1e-9
    with pytest.raises(ValueError, match="astropy.time.Time"):
        earth_angle_at_epoch(2451545.0)
    with pytest.raises(ValueError, match="astropy.time.Time"):
        earth_angle_at_epoch("2011-03-20T00:00:00")


def test_earth_angle_at_epoch_is_erfa_era00_of_the_date():
    """Same algorithm as ERFA's era00 (split date, fraction of a day kept exact)."""
    import erfa

    rng = np.random.default_rng(3)
    d1 = np.round(rng.uniform(2400000.0, 2500000.0, 500)) + 0.5
    d2 = rng.uniform(-0.5, 0.5, 500)
    got = earth_angle_at_epoch(Time(d1, d2, format="jd", scale="ut1"))
    np.testing.assert_allclose(got, erfa.era00(d1, d2), rtol=0, atol=1e-12)
    utc = Time(d1[:20], d2[:20], format="jd", scale="utc")  # a UTC date is taken as UT1
    np.testing.assert_allclose(earth_angle_at_epoch(utc), erfa.era00(utc.jd1, utc.jd2), rtol=0, atol=1e-12)


#: |UT1 - UTC| < 0.9 s (leap seconds) times the Earth rotation angle's rate [rad/s]
ERA_RATE = TWO_PI * 1.00273781191135448 / 86400.0
UT1_UTC_BOUND = 0.9 * ERA_RATE  # 6.6e-5 rad
EPOCHS = ["1973-01-01T00:00:00", "1980-01-01T00:00:00", "1999-12-31T23:59:59", "2011-03-20T00:00:00",
          "2017-01-01T00:00:00", "2020-06-15T06:30:15.25"]
#: on a day that ends with a leap second, astropy's UTC Julian date spreads the day's
#: 86,401 s over one day of JD, so the date taken as UT1 is off by a further 0..1 s
LEAP_DAY_EPOCHS = ["2016-12-31T00:00:00", "2016-12-31T12:00:00", "2016-12-31T23:59:59.5", "2016-12-31T23:59:60.5"]


def _astropy_era(t):
    """astropy's IERS-based ERA (UT1 from its bundled tables, never downloaded) and UT1 - UTC."""
    try:
        with iers.conf.set_temp("auto_download", False), iers.conf.set_temp("iers_degraded_accuracy", "error"):
            return t.earth_rotation_angle("tio").to_value(u.rad), t.delta_ut1_utc
    except Exception as exc:  # noqa: BLE001 - no IERS data for these epochs offline
        pytest.skip(f"astropy cannot give UT1 offline here: {exc!r}")


@pytest.mark.parametrize("iso", EPOCHS + LEAP_DAY_EPOCHS)
def test_earth_angle_at_epoch_against_astropy_iers(iso):
    """Against ``Time.earth_rotation_angle('tio')`` with IERS UT1: within (UT1 - UTC) * rate."""
    t = Time(iso, scale="utc")
    want, dut1 = _astropy_era(t)
    got = earth_angle_at_epoch(t)
    diff = float(np.angle(np.exp(1j * (got - want))))  # signed, in (-pi, pi]
    assert abs(diff) <= UT1_UTC_BOUND
    # the whole difference is the UT1 - UTC term: ERA(UTC) - ERA(UT1) = -(UT1 - UTC) * rate
    assert abs(float(dut1)) < 0.9
    if iso in LEAP_DAY_EPOCHS:
        # s SI seconds into the 86,401-s day are s * 86400/86401 s of JD: a further -s/86401 s
        s = (t - Time(iso[:10], scale="utc")).to_value(u.s)
        assert diff == pytest.approx(-(float(dut1) + s / 86401.0) * ERA_RATE, abs=1e-10)
    else:
        assert diff == pytest.approx(-float(dut1) * ERA_RATE, abs=1e-10)
    # a UT1 epoch (here astropy's own conversion) is used as given: astropy's value
    assert float(angdiff(earth_angle_at_epoch(t.ut1), want)) < 1e-11


def test_earth_angle_at_epoch_reads_no_iers_table(monkeypatch):
    """Every scale but UT1 goes to UTC without IERS data (leap seconds only), offline."""
    import astropy.utils.data

    def refuse(*args, **kwargs):
        raise AssertionError("earth_angle_at_epoch read an IERS table or reached for the network")

    for cls in (iers.IERS_Auto, iers.IERS_A, iers.IERS_B, iers.IERS):
        monkeypatch.setattr(cls, "open", classmethod(refuse))
    monkeypatch.setattr(astropy.utils.data, "download_file", refuse)
    utc = Time("2011-03-20T00:00:00", scale="utc")
    theta = earth_angle_at_epoch(utc)
    assert 0.0 <= theta < TWO_PI and isinstance(theta, float)
    for scale in ("tai", "tt", "tdb", "tcg", "tcb"):
        assert float(angdiff(earth_angle_at_epoch(getattr(utc, scale)), theta)) < 1e-11, scale
    # a datetime (naive = UTC, or aware) is the same instant
    assert earth_angle_at_epoch(_dt.datetime(2011, 3, 20)) == pytest.approx(theta, abs=1e-12)
    east = _dt.timezone(_dt.timedelta(hours=5, minutes=30))
    assert earth_angle_at_epoch(_dt.datetime(2011, 3, 20, 5, 30, tzinfo=east)) == pytest.approx(theta, abs=1e-12)
    later = _dt.datetime(2020, 6, 15, 6, 30, 15, 250000)
    assert earth_angle_at_epoch(later) == pytest.approx(earth_angle_at_epoch(Time(later, scale="utc")), abs=1e-11)
    with pytest.raises(ValueError, match="cannot be converted to UTC"):
        earth_angle_at_epoch(Time("2011-03-20T00:00:00", scale="local"))


def test_orbits_import_and_earth_angle_do_not_import_astropy():
    code = ("import datetime, sys, orbits\n"
            "from orbits.earth import earth_angle_at_epoch\n"
            "earth_angle_at_epoch(datetime.datetime(2011, 3, 20))\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'astropy', 'erfa'}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "astropy" not in out and "erfa" not in out, out


# ----------------------------------------------------------------------- frames
def test_rotation_round_trip_and_broadcasting(fp_raise):
    rng = np.random.default_rng(5)
    r = rng.normal(size=(6, 40, 2)) * 1e4
    v = rng.normal(size=(6, 40, 2))
    theta = rng.uniform(0, TWO_PI, 40)  # one Earth angle per time
    rf, vf = inertial_to_fixed(r, theta, v)
    assert rf.shape == vf.shape == (6, 40, 2)
    r2, v2 = fixed_to_inertial(rf, theta, vf)
    np.testing.assert_allclose(r2, r, rtol=0, atol=1e-10)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(rf, axis=-1), np.linalg.norm(r, axis=-1), rtol=1e-14)
    # polar angles shift by -theta
    _, ang = to_polar(r)
    _, angf = to_polar(rf)
    assert np.max(angdiff(angf, ang - theta)) < 1e-12
    assert inertial_to_fixed(r[0, 0], 0.7).shape == (2,)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        inertial_to_fixed(np.zeros((3, 3)), 0.0)


def test_transport_term():
    theta = 0.4
    r = np.array([7000.0, 1000.0])
    # at rest in the inertial frame: seen from the Earth it moves clockwise at omega_E
    rf, vf = inertial_to_fixed(r, theta, np.zeros(2))
    np.testing.assert_allclose(vf, -OMEGA_EARTH * np.array([-rf[1], rf[0]]), rtol=1e-14)
    # co-rotating with the Earth: at rest in the fixed frame
    v_co = OMEGA_EARTH * np.array([-r[1], r[0]])
    _, vf = inertial_to_fixed(r, theta, v_co)
    np.testing.assert_allclose(vf, 0.0, atol=1e-18)
    _, v_back = fixed_to_inertial(rf, theta, np.zeros(2))
    np.testing.assert_allclose(v_back, v_co, rtol=1e-14)


def test_polar_helpers():
    ang = np.linspace(-7, 7, 57)
    p = from_polar(3.0, ang)
    rad, a2 = to_polar(p)
    np.testing.assert_allclose(rad, 3.0)
    assert np.all((a2 >= 0) & (a2 < TWO_PI))
    assert np.max(angdiff(a2, ang)) < 1e-14
    np.testing.assert_allclose(rotate([1.0, 0.0], np.pi / 2), [0.0, 1.0], atol=1e-16)


# ------------------------------------------------------------------- GEO object
def test_geo_object_is_fixed_in_the_earth_frame():
    theta0 = 1.3
    lon = 0.25  # Earth-fixed longitude of the GEO slot
    pop = OrbitPopulation(R_GEO, 0.0, 0.0, lon + theta0)  # inertial angle at t = 0
    t = np.linspace(0.0, 2 * SIDEREAL_DAY, 2001)
    r, v = pop.propagate(t)
    th = earth_angle(t, theta0)
    rf, vf = inertial_to_fixed(r, th, v)
    rad, ang = to_polar(rf[0])
    assert np.max(angdiff(ang, lon)) < 1e-6
    np.testing.assert_allclose(rad, R_GEO, rtol=1e-13)
    assert np.max(np.linalg.norm(vf[0], axis=-1)) < 1e-9  # km/s
    assert np.sqrt(MU_EARTH / R_GEO) == pytest.approx(OMEGA_EARTH * R_GEO, rel=1e-14)


# ----------------------------------------------------------------- ground sites
def test_ground_sites_rotate_with_the_earth(fp_raise):
    sites = GroundSites([0.0, 1.0, 4.0], [0.0, 0.5, 3.0])
    t = np.linspace(0.0, SIDEREAL_DAY, 1441)
    theta0 = 0.7
    r, v = sites.propagate(t, theta0=theta0)
    assert r.shape == v.shape == (3, 1441, 2)
    rad, ang = to_polar(r)
    np.testing.assert_allclose(rad, np.broadcast_to(sites.radius[:, None], rad.shape), rtol=1e-14)  # r dot = 0
    rate = np.diff(np.unwrap(ang, axis=1), axis=1) / np.diff(t)
    np.testing.assert_allclose(rate, OMEGA_EARTH, rtol=1e-9)  # theta' = omega_E (5.18)
    h = r[..., 0] * v[..., 1] - r[..., 1] * v[..., 0]
    np.testing.assert_allclose(h / rad**2, OMEGA_EARTH, rtol=1e-13)
    rf, vf = inertial_to_fixed(r, earth_angle(t, theta0), v)
    np.testing.assert_allclose(rf, np.broadcast_to(sites.fixed_positions[:, None, :], rf.shape), rtol=0, atol=1e-9)
    np.testing.assert_allclose(vf, 0.0, atol=1e-15)
    r1, v1 = sites.propagate(100.0, theta0)
    assert r1.shape == (3, 2)
    np.testing.assert_allclose(r1, sites.propagate(np.array([100.0]), theta0)[0][:, 0])
    np.testing.assert_allclose(sites.fixed_positions[0], [R_EARTH, 0.0])


def test_ground_sites_units_indexing_and_validation():
    s = GroundSites(90 * u.deg, 1 * u.km)
    assert s.longitude[0] == pytest.approx(np.pi / 2) and s.radius[0] == pytest.approx(R_EARTH + 1)
    sites = GroundSites(np.linspace(0, 3, 4))
    assert len(sites) == 4 and len(sites[1:3]) == 2 and np.all(sites.altitude == 0.0)
    with pytest.raises(ValueError, match=r"altitude\[1\] = -1\.0 km: expected an altitude >= 0"):
        GroundSites([0.0, 1.0], [0.0, -1.0])
    assert GroundSites(0.0, -1.0, allow_below_surface=True).radius[0] == R_EARTH - 1.0
    with pytest.raises(ValueError, match=r"altitude = -7000\.0 km: expected an altitude above -R_EARTH"):
        GroundSites(0.0, -7000.0, allow_below_surface=True)
    with pytest.raises(ValueError, match=r"longitude\[2\] = nan rad: expected a finite angle"):
        GroundSites([0.0, 1.0, np.nan])
    with pytest.raises(ValueError, match="mismatched shapes"):
        GroundSites([0.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="scalar or a 1-D"):
        sites.propagate(np.zeros((2, 2)))


def test_rotate_broadcasts_like_complex_multiplication():
    rng = np.random.default_rng(3)
    for shape, angle in [((5, 2), 0.7), ((2,), rng.uniform(-7, 7, 4)), ((3, 4, 2), rng.uniform(-7, 7, 4)),
                         ((6, 2), rng.uniform(-7, 7, 6)), ((1, 2), rng.uniform(-7, 7, (3, 1)))]:
        r = rng.normal(size=shape) * 7000.0
        got = rotate(r, angle)
        z = (r[..., 0] + 1j * r[..., 1]) * np.exp(1j * np.asarray(angle))
        assert got.shape == z.shape + (2,)
        np.testing.assert_allclose(got[..., 0], z.real, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got[..., 1], z.imag, rtol=0, atol=1e-9)


@pytest.mark.parametrize("t", ["0", b"0", True, np.array(["1", "2"])])
def test_a_text_or_a_bool_is_not_a_time(t):
    from orbits.earth import earth_angle

    with pytest.raises(ValueError, match=r"^t = .* is not a number or an array of numbers"):
        earth_angle(t)
