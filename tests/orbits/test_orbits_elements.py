"""Elements <-> state and the anomaly conversions."""

import astropy.units as u
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orbits.constants import MU_EARTH
from orbits.elements import (
    E_CIRCULAR,
    eccentric_to_mean,
    eccentric_to_true,
    elements_to_state,
    inverse_semi_major_axis,
    mean_to_eccentric,
    mean_to_true,
    state_to_elements,
    true_to_eccentric,
    true_to_mean,
)

TWO_PI = 2 * np.pi


def wrapped(x):
    """x mapped to (-pi, pi]: distance between angles."""
    return np.abs(np.angle(np.exp(1j * np.asarray(x))))


def test_known_anomalies():
    # e = 0.5, nu = 90 deg: tan(E/2) = sqrt(1/3) tan(45 deg) -> E = 60 deg
    assert true_to_eccentric(np.pi / 2, 0.5) == pytest.approx(np.pi / 3, abs=1e-15)
    assert true_to_mean(np.pi / 2, 0.5) == pytest.approx(np.pi / 3 - 0.5 * np.sin(np.pi / 3), abs=1e-15)
    assert eccentric_to_true(np.pi / 3, 0.5) == pytest.approx(np.pi / 2, abs=1e-15)
    # apsides map to themselves; e = 0 is the identity
    np.testing.assert_allclose(true_to_eccentric([0.0, np.pi, -np.pi], 0.8), [0.0, np.pi, -np.pi], atol=1e-15)
    nu = np.linspace(-10, 10, 41)
    np.testing.assert_allclose(true_to_mean(nu, 0.0), nu, atol=1e-14)
    np.testing.assert_allclose(mean_to_true(nu, 0.0), nu, atol=1e-14)


@pytest.mark.parametrize("e", [0.0, 0.1, 0.73, 0.99, 1 - 1e-9])
@pytest.mark.parametrize("revolutions", [0, 3])
def test_anomaly_chain_inverse_and_revolution(fp_raise, e, revolutions):
    nu = np.linspace(-np.pi + 1e-3, np.pi - 1e-3, 2001) + 2 * np.pi * revolutions
    M = true_to_mean(nu, e)
    assert np.all(np.diff(M) >= 0)  # monotone: the revolution is kept
    assert np.all(np.abs(M - nu) < np.pi + 1e-12)
    # Inherent conditioning: an error of one ulp of M moves nu by
    # dnu/dM = (1 + e cos nu)^2 / (1 - e^2)^1.5 (about 1e13 for e = 1 - 1e-9).
    cond = (1 + e * np.cos(nu)) ** 2 / (1 - e * e) ** 1.5
    tol = 4 * np.spacing(np.maximum(np.abs(M), 1.0)) * cond + 1e-13
    assert np.all(np.abs(mean_to_true(M, e) - nu) <= tol)
    E = true_to_eccentric(nu, e)
    cond_nu = np.sqrt(1 - e * e) / (1 - e * np.cos(E))  # dnu/dE
    assert np.all(np.abs(eccentric_to_true(E, e) - nu) <= 4 * np.spacing(np.maximum(np.abs(E), 1.0)) * cond_nu + 1e-13)
    condE = 1.0 / (1.0 - e * np.cos(E))
    assert np.all(np.abs(mean_to_eccentric(eccentric_to_mean(E, e), e) - E) <= 4 * np.spacing(np.maximum(np.abs(M), 1.0)) * condE + 1e-13)


def test_state_at_perigee_and_apogee():
    a, e, om = 26_600.0, 0.74, 1.1
    r, v = elements_to_state(a, e, om, [0.0, np.pi])
    np.testing.assert_allclose(r[0], a * (1 - e) * np.array([np.cos(om), np.sin(om)]), rtol=1e-14)
    np.testing.assert_allclose(r[1], -a * (1 + e) * np.array([np.cos(om), np.sin(om)]), rtol=1e-14)
    vp = np.sqrt(MU_EARTH / a * (1 + e) / (1 - e))
    np.testing.assert_allclose(v[0], vp * np.array([-np.sin(om), np.cos(om)]), rtol=1e-14)
    assert np.dot(r[1], v[1]) == pytest.approx(0.0, abs=1e-9)


def _no_tiny(x):
    """0 for |x| < 1e-100: keeps products of tiny inputs from underflowing under fp_raise."""
    return 0.0 if abs(x) < 1e-100 else x


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    a=st.floats(6_600.0, 200_000.0),
    e=st.floats(0.0, 0.99).map(_no_tiny),
    om=st.floats(-10.0, 10.0).map(_no_tiny),
    nu=st.floats(-10.0, 10.0).map(_no_tiny),
)
def test_state_matches_seed_polar_dynamics(fp_raise, a, e, om, nu):
    """Seed eq. 5.19: r' = sqrt(mu/p) e sin(nu), theta' = sqrt(mu/p) (1 + e cos nu) / r."""
    r, v = elements_to_state(a, e, om, nu)
    p = a * (1 - e * e)
    rn = np.hypot(*r)
    assert rn == pytest.approx(p / (1 + e * np.cos(nu)), rel=1e-14)
    assert np.arctan2(r[1], r[0]) == pytest.approx(np.angle(np.exp(1j * (om + nu))), abs=1e-12)
    k = np.sqrt(MU_EARTH / p)
    rhat = r / rn
    that = np.array([-rhat[1], rhat[0]])
    assert np.dot(v, rhat) == pytest.approx(k * e * np.sin(nu), abs=1e-12 * k)
    assert np.dot(v, that) / rn == pytest.approx(k * (1 + e * np.cos(nu)) / rn, rel=1e-13)
    # vis-viva
    assert np.dot(v, v) == pytest.approx(MU_EARTH * (2 / rn - 1 / a), rel=1e-12)


@settings(max_examples=80, deadline=None)
@given(
    a=st.floats(6_600.0, 200_000.0),
    e=st.one_of(st.floats(0.0, 0.99), st.floats(1e-10, 1e-5), st.just(0.0)),
    om=st.floats(0.0, TWO_PI, exclude_max=True),
    nu=st.floats(0.0, TWO_PI, exclude_max=True),
)
def test_elements_state_round_trip(a, e, om, nu):
    r, v = elements_to_state(a, e, om, nu)
    el = state_to_elements(r, v)
    assert el.a == pytest.approx(a, rel=1e-11)
    assert el.e == pytest.approx(e, abs=1e-11)
    for ang in (el.omega, el.nu, el.M):
        assert 0.0 <= ang < TWO_PI
    # argument of latitude is always well defined
    assert wrapped(el.omega + el.nu - (om + nu)) <= 1e-11
    if e > 1e-6:  # omega and nu separately, conditioned by 1/e
        assert wrapped(el.omega - om) <= 1e-14 / e + 1e-12
        assert wrapped(el.nu - nu) <= 1e-14 / e + 1e-12
    assert wrapped(el.M - true_to_mean(el.nu, el.e)) <= 1e-12
    # and back to the same state
    r2, v2 = elements_to_state(el.a, el.e, el.omega, el.nu)
    np.testing.assert_allclose(r2, r, rtol=0, atol=1e-11 * a)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-11 * np.linalg.norm(v))


@given(
    a=st.floats(6_600.0, 200_000.0),
    e=st.floats(0.0, 0.99),
    om=st.floats(0.0, TWO_PI, exclude_max=True),
    nu=st.floats(0.0, TWO_PI, exclude_max=True),
)
def test_inverse_semi_major_axis_of_an_ellipse(a, e, om, nu):
    """1 / a from a state built from its elements, at any point of the orbit."""
    r, v = elements_to_state(a, e, om, nu)
    assert inverse_semi_major_axis(r, v) == pytest.approx(1.0 / a, rel=1e-10)


def test_inverse_semi_major_axis_unbound_and_degenerate():
    r = np.array([[7000.0, 0.0], [7000.0, 0.0], [7000.0, 0.0], [0.0, 0.0], [np.nan, 0.0]])
    v_esc = np.sqrt(2 * MU_EARTH / 7000.0)
    v = np.array([[0.0, v_esc], [0.0, 1.5 * v_esc], [0.0, 0.5 * v_esc], [0.0, 1.0], [0.0, 1.0]])
    with np.errstate(all="raise"):
        inv = inverse_semi_major_axis(r, v)
    assert inv[0] == pytest.approx(0.0, abs=1e-18)  # parabolic
    assert inv[1] < 0.0 < inv[2]  # hyperbolic, bound
    assert np.isposinf(inv[3]) and np.isnan(inv[4])
    assert inverse_semi_major_axis(r[0], v[2]).shape == ()


def test_near_circular_convention():
    theta = np.array([0.3, 2.0, 5.5])
    rad = 42_164.17
    r = rad * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    vc = np.sqrt(MU_EARTH / rad)
    v = vc * np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    el = state_to_elements(r, v)
    assert np.all(el.e == 0.0) and np.all(el.omega == 0.0)
    np.testing.assert_allclose(el.nu, theta, atol=1e-12)
    np.testing.assert_allclose(el.M, theta, atol=1e-12)
    assert E_CIRCULAR == 1e-11


def test_unsupported_states():
    r = np.array([[7000.0, 0.0], [7000.0, 0.0], [7000.0, 0.0]])
    v = np.array([[0.0, -7.5], [0.0, 12.0], [3.0, 0.0]])  # retrograde, hyperbolic, radial
    el = state_to_elements(r, v)
    assert np.all(np.isnan([el.a[0], el.e[0], el.omega[0], el.nu[0], el.M[0]]))
    assert el.a[1] < 0 and el.e[1] > 1 and np.isnan(el.M[1]) and np.isfinite(el.nu[1])
    assert np.isnan(el.a[2])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        state_to_elements(np.zeros((3, 3)), np.zeros((3, 3)))


def test_shapes_and_units():
    a = np.full((4, 3), 7000.0)
    r, v = elements_to_state(a, 0.1, 0.2, np.linspace(0, 1, 3))
    assert r.shape == v.shape == (4, 3, 2)
    el = state_to_elements(r, v)
    assert el.a.shape == (4, 3)
    single = state_to_elements(r[0, 0], v[0, 0])
    assert isinstance(single.a, float) and single.a == pytest.approx(7000.0, rel=1e-12)
    rq, vq = elements_to_state(7000 * u.km, 0.1, 90 * u.deg, 0.5 * u.rad)
    r0, v0 = elements_to_state(7000.0, 0.1, np.pi / 2, 0.5)
    np.testing.assert_allclose(rq, r0)
    np.testing.assert_allclose(vq, v0)
    rm, vm = elements_to_state(7000.0, 0.1, 0.2, 0.3, mu=398600.0)
    assert np.linalg.norm(vm) < np.linalg.norm(elements_to_state(7000.0, 0.1, 0.2, 0.3)[1])
