"""orbits.twobody: universal-variable propagation against numerical integration, the
conservation laws, OrbitPopulation, and its validation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from orbits.constants import MU_EARTH, R_GEO
from orbits.elements import elements_to_state
from orbits.population import OrbitPopulation
from orbits.twobody import propagate_components, propagate_states, stumpff


def _two_body(t, y):
    r3 = np.hypot(y[0], y[1]) ** 3
    return [y[2], y[3], -MU_EARTH * y[0] / r3, -MU_EARTH * y[1] / r3]


def _integrate(r, v, dt):
    sol = solve_ivp(_two_body, [0.0, dt], [*r, *v], method="DOP853", rtol=1e-12, atol=1e-12 * np.linalg.norm(r))
    return sol.y[:2, -1], sol.y[2:, -1]


def _state(a, e, omega=0.7, nu=0.3):
    r, v = elements_to_state(np.array([a]), np.array([e]), np.array([omega]), np.array([nu]))
    return r[0], v[0]


def _hyperbola(rp, e, nu, mu=MU_EARTH):
    p = rp * (1.0 + e)
    rr = p / (1.0 + e * np.cos(nu))
    r = rr * np.array([np.cos(nu), np.sin(nu)])
    v = np.sqrt(mu / p) * np.array([-np.sin(nu), e + np.cos(nu)])
    return r, v


ELLIPSES = {
    "LEO": (_state(7000.0, 0.001), 3 * 5828.5),
    "MEO": (_state(26_560.0, 0.01), 40_000.0),
    "GEO": (_state(R_GEO, 0.0), 86_164.0),
    "e=0.5": (_state(20_000.0, 0.5), 50_000.0),
    "e=0.9": (_state(70_000.0, 0.9, nu=0.01), 150_000.0),
}
HYPERBOLAS = {
    "e=1.2": (_hyperbola(7000.0, 1.2, -0.5), 20_000.0),
    "e=3": (_hyperbola(8000.0, 3.0, 0.2), 30_000.0),
    "near-parabolic e=1.0001": (_hyperbola(7000.0, 1.0001, 0.1), 20_000.0),
}


@pytest.mark.parametrize("name", list(ELLIPSES) + list(HYPERBOLAS))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_matches_numerical_integration(name, sign):
    """DOP853 at rtol 1e-12: agreement to 1e-9 of |r|, |v| at several times, both signs."""
    (r0, v0), span = ELLIPSES.get(name) or HYPERBOLAS[name]
    for frac in (0.003, 0.1, 0.37, 1.0):
        dt = sign * frac * span
        r_ref, v_ref = _integrate(r0, v0, dt)
        r1, v1 = propagate_states(r0[None], v0[None], dt)
        np.testing.assert_allclose(r1[0], r_ref, rtol=0, atol=1e-9 * np.linalg.norm(r_ref))
        np.testing.assert_allclose(v1[0], v_ref, rtol=0, atol=1e-9 * np.linalg.norm(v_ref))


def test_vectorised_over_states_with_per_state_dt():
    """One call over a mix of conics and dt (P,) equals the one-state calls."""
    states = [s for s, _ in ELLIPSES.values()] + [s for s, _ in HYPERBOLAS.values()]
    r = np.array([s[0] for s in states])
    v = np.array([s[1] for s in states])
    dt = np.linspace(-40_000.0, 90_000.0, len(states))
    r1, v1 = propagate_states(r, v, dt)
    assert r1.shape == v1.shape == (len(states), 2)
    for i in range(len(states)):
        ri, vi = propagate_states(r[i : i + 1], v[i : i + 1], dt[i])
        np.testing.assert_array_equal(r1[i], ri[0])
        np.testing.assert_array_equal(v1[i], vi[0])


def test_zero_dt_and_round_trip():
    r0, v0 = ELLIPSES["e=0.9"][0]
    r1, v1 = propagate_states(r0[None], v0[None], 0.0)
    np.testing.assert_allclose(r1[0], r0, rtol=1e-15)
    rb, vb = propagate_states(*propagate_states(r0[None], v0[None], 12_345.0), -12_345.0)
    np.testing.assert_allclose(rb[0], r0, rtol=1e-11)
    np.testing.assert_allclose(vb[0], v0, rtol=1e-11)


def test_parabola():
    """e = 1 exactly: Barker's equation t = sqrt(p^3/mu)/2 (D + D^3/3), D = tan(nu/2)."""
    p = 14_000.0
    r0 = np.array([[p / 2.0, 0.0]])
    v0 = np.array([[0.0, np.sqrt(2.0 * MU_EARTH / (p / 2.0))]])
    nu = 1.3
    D = np.tan(nu / 2.0)
    t = 0.5 * np.sqrt(p**3 / MU_EARTH) * (D + D**3 / 3.0)
    r1, _ = propagate_states(r0, v0, t)
    rr = p / (1.0 + np.cos(nu))
    np.testing.assert_allclose(r1[0], rr * np.array([np.cos(nu), np.sin(nu)]), rtol=1e-11)


def test_agrees_with_orbit_population():
    rng = np.random.default_rng(5)
    n = 2000
    e = rng.uniform(0.0, 0.9, n)
    a = rng.uniform(7000.0, 30_000.0, n) / (1.0 - e)
    pop = OrbitPopulation(a, e, rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n))
    r0, v0 = pop.propagate(0.0)
    for t in (60.0, 3000.0, -7200.0, 250_000.0):
        r1, v1 = propagate_states(r0, v0, t)
        rp, vp = pop.propagate(t)
        scale_r = np.linalg.norm(rp, axis=1)[:, None]
        scale_v = np.linalg.norm(vp, axis=1)[:, None]
        assert np.all(np.abs(r1 - rp) <= 1e-9 * scale_r)
        assert np.all(np.abs(v1 - vp) <= 1e-9 * scale_v)


def test_stumpff_series_meets_closed_forms():
    """The series branch (|psi| <= 1) and the closed forms agree at the switch."""
    c2a, c3a = stumpff(np.array([1.0, -1.0]))
    c2b = np.array([(1 - np.cos(1.0)) / 1.0, (np.cosh(1.0) - 1.0) / 1.0])
    c3b = np.array([1.0 - np.sin(1.0), np.sinh(1.0) - 1.0])
    np.testing.assert_allclose(c2a, c2b, rtol=2e-15)
    np.testing.assert_allclose(c3a, c3b, rtol=2e-15)
    np.testing.assert_allclose(stumpff(np.array([0.0]))[0], [0.5], rtol=0)


@settings(max_examples=60, deadline=None)
@given(
    rp=st.floats(6600.0, 50_000.0),
    e=st.floats(0.0, 3.0),
    nu=st.floats(-1.5, 1.5),
    dt=st.floats(-2e5, 2e5),
)
def test_energy_and_angular_momentum_are_conserved(rp, e, nu, dt):
    r0, v0 = _hyperbola(rp, e, nu)  # the conic formulas hold for any e >= 0
    r1, v1 = propagate_states(r0[None], v0[None], dt)
    r1, v1 = r1[0], v1[0]

    def invariants(r, v):
        return 0.5 * v @ v - MU_EARTH / np.linalg.norm(r), r[0] * v[1] - r[1] * v[0]

    eps0, h0 = invariants(r0, v0)
    eps1, h1 = invariants(r1, v1)
    scale = MU_EARTH / rp
    assert abs(eps1 - eps0) <= 1e-9 * scale
    assert abs(h1 - h0) <= 1e-9 * abs(h0)


@pytest.mark.parametrize(
    "r, v, dt, match",
    [
        ([[7000.0, np.nan]], [[0.0, 7.5]], 1.0, "r\\[0\\]"),
        ([[7000.0, 0.0]], [[np.inf, 7.5]], 1.0, "v\\[0\\]"),
        ([[7000.0, 0.0]], [[0.0, 7.5]], np.nan, "dt\\[0\\]"),
        ([[0.0, 0.0]], [[0.0, 7.5]], 1.0, "nonzero position"),
        ([[7000.0, 0.0]], [[0.0, 7.5, 1.0]], 1.0, "shape"),
        ([[7000.0, 0.0]], [[0.0, 7.5]], [1.0, 2.0], "dt must"),
    ],
)
def test_rejects_bad_input(r, v, dt, match):
    with pytest.raises(ValueError, match=match):
        propagate_states(r, v, dt)


def test_rejects_bad_mu():
    with pytest.raises(ValueError, match="mu"):
        propagate_states([[7000.0, 0.0]], [[0.0, 7.5]], 1.0, mu=0.0)


def test_propagate_components_in_place_including_the_robust_path():
    """out=rv: fast-path states and flagged ones (a long dt, redone by the bracketed
    solver from the input kept in place) equal the out-of-place result."""
    r0, v0 = ELLIPSES["e=0.9"][0]
    r1, v1 = ELLIPSES["LEO"][0]
    rv = np.ascontiguousarray(np.array([[*r0, *v0], [*r1, *v1]]).T)
    dt = np.array([60.0, 123_456.0])  # the second is far beyond the fast path
    ref = propagate_components(rv, dt)
    buf = rv.copy()
    assert propagate_components(buf, dt, out=buf) is buf
    np.testing.assert_array_equal(buf, ref)
