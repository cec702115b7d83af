"""Look values (ssa.track.values): miss probability, track and cell look values, Renyi gain."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate

from ssa.core.decision import sequential_decision
from ssa.core.estimation import estimation_risks, uniform_miss_probability
from ssa.core.information import bernoulli_renyi_gain
from ssa.track.values import (
    categorical_renyi_gain,
    position_miss_probability,
    ternary_look_value,
    track_look_value,
)

LIK3 = np.array([[0.8, 0.1, 0.1], [0.2, 0.7, 0.1], [0.1, 0.15, 0.75]])  # seed (5.15)


def _rot(t):
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def _covs(rng, n, s1_exp=(-2, 2), ratio_exp=(-2, 0)):
    out = []
    for _ in range(n):
        s1 = 10 ** rng.uniform(*s1_exp)
        s2 = s1 * 10 ** rng.uniform(*ratio_exp)
        r = _rot(rng.uniform(0, math.pi))
        out.append(r @ np.diag([s1**2, s2**2]) @ r.T)
    return np.array(out)


def _polar_reference(P, eps):
    """P(||e|| > eps) = (2 / pi) int_0^{pi/2} exp(-eps^2 / (2 (l1 sin^2 + l2 cos^2))) dt
    (polar coordinates of the standardised error): an independent adaptive quadrature."""
    l2, l1 = np.clip(np.linalg.eigvalsh(P), 0, None)

    def f(t):
        d = l1 * math.cos(t) ** 2 + l2 * math.sin(t) ** 2
        return math.exp(-eps * eps / (2 * d)) if d > 0 else 0.0

    pts = [math.atan(x) for x in np.logspace(-12, 0, 25)]
    v, _ = integrate.quad(f, 0, math.pi / 2, points=pts, limit=500, epsabs=1e-15, epsrel=1e-13)
    return 2 / math.pi * v


def test_miss_probability_matches_core_exact_quadrature():
    rng = np.random.default_rng(0)
    P = _covs(rng, 60)
    for eps in (0.3, 1.0, 4.0):
        want = uniform_miss_probability(P, eps, method="exact")
        assert np.max(np.abs(position_miss_probability(P, eps) - want)) < 1e-8


def test_miss_probability_elongated_against_adaptive_polar_quadrature():
    # along-track sigma >> epsilon >> radial sigma, and the reverse: sigma ratios to 1e-7
    rng = np.random.default_rng(1)
    P = _covs(rng, 300, s1_exp=(-3, 3), ratio_exp=(-7, 0))
    got = position_miss_probability(P, 1.0)
    want = np.array([_polar_reference(p, 1.0) for p in P])
    assert np.max(np.abs(got - want)) < 1e-11
    small = want > 1e-200
    assert np.max(np.abs(got - want)[small] / want[small]) < 1e-9  # no cancellation in the tail


def test_miss_probability_monte_carlo():
    rng = np.random.default_rng(2)
    P = _covs(rng, 5, s1_exp=(-0.5, 0.5), ratio_exp=(-1, 0))
    n = 200_000
    got = position_miss_probability(P, 1.0)
    for p, g in zip(P, got):
        e = rng.multivariate_normal(np.zeros(2), p, size=n)
        frac = np.mean(np.hypot(e[:, 0], e[:, 1]) > 1.0)
        assert abs(frac - g) < 5 * math.sqrt(g * (1 - g) / n) + 1e-12


def test_miss_probability_edges():
    # isotropic: P(||e|| > eps) = exp(-eps^2 / (2 s^2)) (Rayleigh)
    s = 0.7
    assert position_miss_probability(np.array([np.eye(2) * s * s]), 1.0)[0] == pytest.approx(math.exp(-1 / (2 * s * s)), rel=1e-12)
    # degenerate: one zero variance is the 1-D erfc; zero covariance never misses
    P = np.array([np.diag([0.5**2, 0.0]), np.zeros((2, 2)), np.diag([0.0, 2.0**2])])
    got = position_miss_probability(P, 1.0)
    assert got[0] == pytest.approx(math.erfc(1 / (0.5 * math.sqrt(2))), rel=1e-12)
    assert got[1] == 0.0
    assert got[2] == pytest.approx(math.erfc(1 / (2 * math.sqrt(2))), rel=1e-12)
    assert position_miss_probability(np.zeros((0, 2, 2)), 1.0).shape == (0,)
    for bad in [(np.array([-np.eye(2)]), 1.0), (np.eye(2)[None], 0.0), (np.eye(3)[None], 1.0), (np.full((1, 2, 2), np.nan), 1.0)]:
        with pytest.raises(ValueError):
            position_miss_probability(*bad)


def test_track_look_value_is_r0_minus_r1_of_core_estimation_risks():
    rng = np.random.default_rng(3)
    t = 20
    a = rng.normal(size=(t, 4, 4))
    pred = a @ np.swapaxes(a, 1, 2) * 0.3 + 0.01 * np.eye(4)
    post = pred * rng.uniform(0.1, 0.9, (t, 1, 1))
    c_obs = rng.uniform(0, 0.2, t)
    got = track_look_value(pred, post, 0.8, c_e=(1.0, 0.5), kappa=0.3, c_obs=c_obs)
    r = estimation_risks(pred[:, :2, :2], post[:, :2, :2], c_e=(1.0, 0.5), kappa=0.3, c_obs=c_obs, epsilon=0.8)
    assert np.max(np.abs(got - (r[:, 0] - r[:, 1]))) < 1e-8
    with pytest.raises(ValueError, match="same shape"):
        track_look_value(pred, post[:3], 1.0)


def _brute_renyi(p, L, a):
    out = 0.0
    for y in range(L.shape[1]):
        py = float(p @ L[:, y])
        if py == 0:
            continue
        q = p * L[:, y] / py
        m = p > 0
        out += py * math.log2(np.sum(q[m] ** a * p[m] ** (1 - a))) / (a - 1)
    return out


def test_categorical_renyi_gain_brute_force_and_bernoulli():
    rng = np.random.default_rng(4)
    for k, y, a in [(3, 3, 0.5), (4, 2, 0.3), (2, 5, 2.0)]:
        p = rng.dirichlet(np.ones(k), size=25)
        p[0] = np.eye(k)[0]  # certain state: no gain
        L = rng.dirichlet(np.ones(y), size=k)
        got = categorical_renyi_gain(p, L, alpha=a)
        want = [_brute_renyi(row, L, a) for row in p]
        assert np.allclose(got, want, rtol=1e-12, atol=1e-14)
        assert got[0] == pytest.approx(0.0, abs=1e-15)
    p1 = rng.uniform(0, 1, 50)
    for beta in (0.6, 0.8, 0.95):
        L = np.array([[beta, 1 - beta], [1 - beta, beta]])
        got = categorical_renyi_gain(np.column_stack([1 - p1, p1]), L)
        assert np.allclose(got, bernoulli_renyi_gain(p1, beta), rtol=1e-12, atol=1e-15)
    # nats with base e
    assert categorical_renyi_gain(p[:3], L, base=math.e) == pytest.approx(categorical_renyi_gain(p[:3], L) * math.log(2))
    for bad in [{"alpha": 1.0}, {"alpha": 0.0}, {"base": 1.0}]:
        with pytest.raises(ValueError):
            categorical_renyi_gain(p[:3], L, **bad)


def _brute_look(p, L, cost, c):
    r0 = min(sum(cost[d, x] * p[x] for x in range(len(p))) for d in range(cost.shape[0]))
    r1 = c
    for y in range(L.shape[1]):
        r1 += min(sum(cost[d, x] * p[x] * L[x, y] for x in range(len(p))) for d in range(cost.shape[0]))
    return r0 - r1


def test_ternary_look_value_brute_force_and_sign_of_sequential_decision():
    rng = np.random.default_rng(5)
    n = 4000
    prior = rng.dirichlet([0.5, 0.5, 0.5], size=n)
    cost = np.array([[0.0, 1.0, 2.0], [3.0, 0.0, 1.0], [1.5, 0.5, 0.0]])  # asymmetric: cost[d, x]
    c_obs = rng.uniform(0, 0.1, n)
    with np.errstate(divide="ignore"):
        v = ternary_look_value(np.log(prior), LIK3, cost, c_obs)
    for i in range(0, n, 400):
        assert v[i] == pytest.approx(_brute_look(prior[i], LIK3, cost, c_obs[i]), abs=1e-13)
    ref = sequential_decision(prior, LIK3, c_obs, cost=cost, max_obs=1)
    clear = np.abs(v) > 1e-12
    assert clear.mean() > 0.99
    assert np.array_equal(v[clear] > 0, ref.observe[clear])
    assert 0.05 < ref.observe.mean() < 0.95  # both verdicts exercised
    assert np.allclose(v, ref.risk[:, 0] - ref.risk[:, 1], atol=1e-13)


def test_ternary_look_value_binary_seed_thresholds_and_edges():
    # binary cell (seed 5.2), UCA, beta 0.8: the look verdict over a sweep of priors
    L = np.array([[0.8, 0.2], [0.2, 0.8]])
    p = np.linspace(0, 1, 101)
    with np.errstate(divide="ignore"):
        v = ternary_look_value(np.log(np.column_stack([1 - p, p])), L, None, 0.05)
    ref = sequential_decision(np.column_stack([1 - p, p]), L, 0.05, max_obs=1)
    clear = np.abs(v) > 1e-12
    assert np.array_equal(v[clear] > 0, ref.observe[clear])
    # unnormalised log rows are renormalised; a certain cell is never worth a look
    assert ternary_look_value(np.log([[2.0, 2.0]]), L, None, 0.0)[0] == pytest.approx(
        ternary_look_value(np.log([[0.5, 0.5]]), L, None, 0.0)[0])
    with np.errstate(divide="ignore"):
        assert ternary_look_value(np.log([[1.0, 0.0]]), L, None, 0.01)[0] == pytest.approx(-0.01)
    for bad in [(np.zeros((1, 3)), L), (np.full((1, 2), np.nan), L), (np.full((1, 2), -np.inf), L)]:
        with pytest.raises(ValueError):
            ternary_look_value(*bad, None, 0.0)
    with pytest.raises(ValueError, match="c_obs"):
        ternary_look_value(np.zeros((1, 2)), L, None, -1.0)


def test_ternary_look_value_any_k():
    rng = np.random.default_rng(6)
    for k in (2, 4):
        prior = rng.dirichlet(np.ones(k), size=200)
        L = rng.dirichlet(np.ones(k) * 0.5, size=k)
        cost = rng.uniform(0, 2, (k, k))
        np.fill_diagonal(cost, 0)
        v = ternary_look_value(np.log(prior), L, cost, 0.02)
        want = [_brute_look(p, L, cost, 0.02) for p in prior]
        assert np.allclose(v, want, atol=1e-13)
        ref = sequential_decision(prior, L, 0.02, cost=cost, max_obs=1, backend="numpy")
        assert np.allclose(v, ref.risk[:, 0] - ref.risk[:, 1], atol=1e-13)


def test_categorical_renyi_gain_two_looks_as_one_product_likelihood():
    """Two independent looks: the gain of the product likelihood equals a brute force too."""
    rng = np.random.default_rng(7)
    p = rng.dirichlet(np.ones(3), size=10)
    L2 = np.array([[LIK3[x, y1] * LIK3[x, y2] for y1, y2 in itertools.product(range(3), repeat=2)] for x in range(3)])
    assert np.allclose(categorical_renyi_gain(p, L2), [_brute_renyi(r, L2, 0.5) for r in p], rtol=1e-12)


def test_orbit_horizon_is_keplers_period_against_integration():
    """One period of a closed orbit (Kepler's third law from vis-viva), checked by
    integrating the two-body equations for that long and finding the start again; open
    orbits and long periods get the cap."""
    from scipy.integrate import solve_ivp

    from orbits.constants import MU_EARTH, SIDEREAL_DAY
    from ssa.track.values import orbit_horizon

    r0, a = 7000.0, 8000.0  # perigee 7,000 km, a = 8,000 km: e = 0.125
    vp = math.sqrt(MU_EARTH * (2.0 / r0 - 1.0 / a))
    x = np.array([[r0, 0.0, 0.0, vp], [42164.17, 0.0, 0.0, math.sqrt(MU_EARTH / 42164.17)],
                  [r0, 0.0, 0.0, 1.01 * math.sqrt(2.0 * MU_EARTH / r0)]])
    T = orbit_horizon(x)
    assert T[0] == pytest.approx(2.0 * math.pi * math.sqrt(a**3 / MU_EARTH), rel=1e-12)
    assert T[1] == pytest.approx(SIDEREAL_DAY, rel=1e-6)  # GEO: the period is the cap itself
    assert T[2] == SIDEREAL_DAY  # escaping: capped

    def f(_, y):
        r3 = np.hypot(y[0], y[1]) ** 3
        return [y[2], y[3], -MU_EARTH * y[0] / r3, -MU_EARTH * y[1] / r3]

    end = solve_ivp(f, (0.0, T[0]), x[0], method="DOP853", rtol=1e-12, atol=1e-9).y[:, -1]
    assert np.allclose(end[:2], x[0, :2], atol=1e-4) and np.allclose(end[2:], x[0, 2:], atol=1e-8)
    assert orbit_horizon(x, cap=3600.0).tolist() == [3600.0] * 3


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 40), st.integers(2, 5), st.integers(0, 2**32 - 1), st.sampled_from([0.01, 1.0, 30.0, 700.0]),
       st.floats(0.0, 0.6))
def test_logsumexp_rows_is_scipys_to_the_bit(c, k, seed, scale, p_inf):
    """The row logsumexp the look values use gives scipy's float64 bits, with ties at the
    maximum, -inf entries and all -inf rows (its result is then -inf, as scipy's)."""
    from scipy.special import logsumexp

    from ssa.track.values import logsumexp_rows

    rng = np.random.default_rng(seed)
    a = np.round(rng.normal(scale=scale, size=(c, k)), int(rng.integers(0, 4)))  # rounding makes ties
    a[rng.random((c, k)) < p_inf] = -np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        want = logsumexp(a, axis=1, keepdims=True)
    got = logsumexp_rows(a)
    assert got.shape == want.shape == (c, 1)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
