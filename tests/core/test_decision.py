"""Tests of ssa.core.decision, .thresholds and .policy: the seed's thresholds, brute-force enumeration of every
deterministic decision rule, the binary formulas of 5.2.2.5, and invariants."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.stats import binom

from ssa.core.decision import (
    SequentialDecision,
    count_vectors,
    outcome_matrix,
    sequential_decision,
    StoppingRule,
    should_observe,
    stop_now,
)
from ssa.core.policy import FixedSamplePolicy, SequentialPolicy, make_policy
from ssa.core.thresholds import (
    binary_likelihood,
    binary_thresholds,
    one_look_ahead_detection_risks,
    one_look_ahead_thresholds,
)

LIK3 = np.array([[0.8, 0.1, 0.1], [0.2, 0.7, 0.1], [0.1, 0.15, 0.75]])  # seed (5.15)
BACKENDS = ["numba", "numpy", "numba-generic"]


# ---------------------------------------------------------------------------
# the seed's numbers


def test_binary_thresholds_seed_5_2_2_5():
    lo, hi = binary_thresholds(0.8, 0.05, max_obs=2)
    assert round(lo, 4) == 0.2059 and round(hi, 4) == 0.7941
    # intersection of line 1 (pi0) and line 5 (0.32 pi0 + 0.14): pi0 = 0.14 / 0.68
    assert lo == pytest.approx(0.14 / 0.68, abs=1e-12) and hi == pytest.approx(1 - 0.14 / 0.68, abs=1e-12)


@pytest.mark.parametrize("max_obs", [3, 4, 6])
def test_binary_thresholds_more_looks_do_not_contribute(max_obs):
    """Seed: 'risk functions under L >= 3 ... do not contribute' for beta=0.8, c=0.05."""
    assert binary_thresholds(0.8, 0.05, max_obs=max_obs) == pytest.approx(binary_thresholds(0.8, 0.05, 2), abs=1e-12)


def test_seed_single_cell_walkthrough():
    """5.2.2.5: at pi0 = 0.5 look once (line 3); after Y = 1, pi0 = 0.2 <= pi_L: decide object."""
    lik = binary_likelihood(0.8)
    first = sequential_decision([0.5, 0.5], lik, 0.05, max_obs=2)
    assert first.observe and first.risk[1] == pytest.approx(1 - 0.8 + 0.05)
    assert first.risk[1:].min() == first.risk[1]
    post = np.array([0.5 * 0.2, 0.5 * 0.8]) / 0.5
    second = sequential_decision(post, lik, 0.05, max_obs=2)
    assert not second.observe and second.decision == 1 and second.risk[0] == pytest.approx(0.2)


@pytest.mark.parametrize("c_obs, pi_l", [(0.01, 0.0143), (0.05, 0.0714), (0.1, 0.1429)])
def test_one_look_ahead_thresholds_table_6_3(c_obs, pi_l):
    lo, hi = one_look_ahead_thresholds(0.6, c_obs, c_d0=1.0, c_d1=0.3)
    assert round(lo, 4) == pi_l and round(hi, 4) == round(1 - pi_l, 4)
    assert lo + hi == pytest.approx(1.0, abs=1e-15)


def test_one_look_ahead_thresholds_free_looks():
    assert one_look_ahead_thresholds(0.6, 0.0, 1.0, 0.3) == (0.0, 1.0)
    # equal wrong-decision costs: looking only pays beyond the sensor's error rate m
    assert one_look_ahead_thresholds(0.7, 0.0, 0.5, 0.5) == pytest.approx((0.3, 0.7), abs=1e-15)
    assert one_look_ahead_thresholds(0.6, 0.05, 0.0, 0.3) == pytest.approx((math.nan, math.nan), nan_ok=True)


@pytest.mark.parametrize("beta", [0.3, 0.6, 0.8])
def test_one_look_ahead_thresholds_table_6_2(beta):
    lo, hi = one_look_ahead_thresholds(beta, 0.05)
    assert round(lo, 4) == 0.0714 and round(hi, 4) == 0.9286


def test_one_look_ahead_risks_are_6_3_to_6_8():
    p, beta, c, c0, c1 = 0.3, 0.6, 0.05, 1.0, 0.3
    r = one_look_ahead_detection_risks(p, beta, c, c0, c1)
    np.testing.assert_allclose(
        r, [c0 * p, c0 * (1 - p), c1 * p + c, c1 * (1 - p) + c, c1 * (1 - beta) + c, c1 * beta + c], rtol=1e-15
    )
    assert one_look_ahead_detection_risks(np.zeros((2, 3)), beta, c).shape == (2, 3, 6)


@settings(max_examples=60, deadline=None)
@given(
    beta=st.floats(0.0, 1.0),
    c_obs=st.floats(1e-4, 0.4),
    c_d0=st.floats(0.05, 2.0),
    c_d1=st.floats(0.0, 2.0),
)
def test_one_look_ahead_thresholds_are_the_risk_crossings(beta, c_obs, c_d0, c_d1):
    """Closed-form thresholds = numerical crossings of min(6.3, 6.4) and min(6.5..6.8),
    and both agree with the exact rule (6.5-6.8 are all the rules on one look)."""

    def gap(p):  # stop risk - best look risk
        r = one_look_ahead_detection_risks(p, beta, c_obs, c_d0, c_d1)
        return r[:2].min() - r[2:].min()

    lo, hi = one_look_ahead_thresholds(beta, c_obs, c_d0, c_d1)
    grid = np.linspace(0, 1, 401)
    gaps = np.array([gap(p) for p in grid])
    if math.isnan(lo):
        assert np.all(gaps <= 1e-12)
        return
    assert gap(0.5) > 0
    assert lo == pytest.approx(brentq(gap, 0.0, 0.5, xtol=1e-15), abs=1e-12)
    assert hi == pytest.approx(brentq(gap, 0.5, 1.0, xtol=1e-15), abs=1e-12)
    inside = (grid > lo + 1e-9) & (grid < hi - 1e-9)
    outside = (grid < lo - 1e-9) | (grid > hi + 1e-9)
    assert np.all(gaps[inside] > 0) and np.all(gaps[outside] < 0)
    # the exact rule reproduces (6.3)-(6.8): one look = 4 deterministic rules
    lik = binary_likelihood(beta)
    uca = np.array([[0.0, 1.0], [1.0, 0.0]])
    p = grid[::40]
    prior = np.stack([1 - p, p], axis=-1)
    r = np.array([one_look_ahead_detection_risks(q, beta, c_obs, c_d0, c_d1) for q in p])
    np.testing.assert_allclose(sequential_decision(prior, lik, 0.0, cost=c_d0 * uca, max_obs=0).risk[:, 0], r[:, :2].min(1), atol=1e-14)
    np.testing.assert_allclose(sequential_decision(prior, lik, c_obs, cost=c_d1 * uca, max_obs=1).risk[:, 1], r[:, 2:].min(1), atol=1e-14)


@settings(max_examples=25, deadline=None)
@given(beta=st.floats(0.0, 1.0), c_obs=st.floats(1e-3, 0.3), max_obs=st.integers(1, 5))
def test_binary_thresholds_bound_the_observe_region(beta, c_obs, max_obs):
    lo, hi = binary_thresholds(beta, c_obs, max_obs)
    p0 = np.linspace(0, 1, 501)
    res = sequential_decision(np.stack([p0, 1 - p0], -1), binary_likelihood(beta), c_obs, max_obs=max_obs)
    if math.isnan(lo):
        assert not res.observe.any()
        return
    inside = (p0 > lo + 1e-9) & (p0 < hi - 1e-9)
    outside = (p0 < lo - 1e-9) | (p0 > hi + 1e-9)
    assert res.observe[inside].all() and not res.observe[outside].any()
    assert lo + hi == pytest.approx(1.0, abs=1e-9)


# ---------------------------------------------------------------------------
# brute force: every deterministic rule, enumerated independently


def _outcomes_by_enumeration(lik, n_looks):
    """Count vectors and P(z | j), summed over the ordered sequences of each z."""
    k = lik.shape[0]
    table = {}
    for seq in itertools.product(range(k), repeat=n_looks):
        z = tuple(seq.count(y) for y in range(k))
        probs = np.array([math.prod(lik[j, y] for y in seq) for j in range(k)])
        table[z] = table.get(z, 0.0) + probs
    keys = sorted(table)
    return keys, np.array([table[z] for z in keys])  # (Z, K): column j is b_j


def _brute_force_risk(pi, lik, cost, c_obs, n_looks):
    """min over all rules Delta: outcome -> decision of sum_j pi_j (c_j Delta b_j) + L c (5.13-5.14)."""
    k = len(pi)
    if n_looks == 0:
        return min(sum(cost[i, j] * pi[j] for j in range(k)) for i in range(k))
    _, b = _outcomes_by_enumeration(lik, n_looks)
    rules = np.array(list(itertools.product(range(k), repeat=b.shape[0])))  # (R, Z)
    cond = (cost[rules] * b[None]).sum(axis=1)  # (R, K): R_j(Delta) without c_obs
    return (cond @ pi).min() + n_looks * c_obs


def _brute_force_risk_ordered(pi, lik, cost, c_obs, n_looks):
    """Same, with rules on ordered sequences (a rule may depend on the order of looks)."""
    k = len(pi)
    seqs = list(itertools.product(range(k), repeat=n_looks))
    b = np.array([[math.prod(lik[j, y] for y in seq) for j in range(k)] for seq in seqs])
    rules = np.array(list(itertools.product(range(k), repeat=len(seqs))))
    cond = (cost[rules] * b[None]).sum(axis=1)
    return (cond @ pi).min() + n_looks * c_obs


def _random_case(rng, k, edges=True):
    pi = rng.dirichlet(np.full(k, rng.choice([0.2, 1.0, 5.0])))
    if edges and rng.random() < 0.3:
        pi[rng.integers(k)] = 0.0
        pi /= pi.sum()
    lik = rng.dirichlet(np.ones(k), size=k)
    if edges and rng.random() < 0.3:
        lik[rng.integers(k), rng.integers(k)] = 0.0
        lik /= lik.sum(axis=1, keepdims=True)
    cost = rng.uniform(0, 2, size=(k, k))
    if rng.random() < 0.5:
        cost = np.ones((k, k)) - np.eye(k)
    return pi, lik, cost, rng.choice([0.0, rng.uniform(0, 0.1)])


@pytest.mark.parametrize("k, max_obs, n_cases", [(3, 3, 12), (2, 5, 40)])
def test_risk_equals_minimum_over_every_rule(k, max_obs, n_cases):
    rng = np.random.default_rng(100 + k)
    for _ in range(n_cases):
        pi, lik, cost, c = _random_case(rng, k)
        expect = [_brute_force_risk(pi, lik, cost, c, n) for n in range(max_obs + 1)]
        for backend in BACKENDS:
            res = sequential_decision(pi, lik, c, cost=cost, max_obs=max_obs, backend=backend)
            np.testing.assert_allclose(res.risk, expect, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("k, n_looks", [(2, 1), (2, 2), (2, 3), (2, 4), (3, 1), (3, 2)])
def test_count_vectors_suffice(k, n_looks):
    """Rules on ordered sequences cannot beat rules on count vectors."""
    rng = np.random.default_rng(7 * k + n_looks)
    for _ in range(5):
        pi, lik, cost, c = _random_case(rng, k)
        res = sequential_decision(pi, lik, c, cost=cost, max_obs=n_looks)
        assert res.risk[n_looks] == pytest.approx(_brute_force_risk_ordered(pi, lik, cost, c, n_looks), rel=1e-12, abs=1e-14)


def test_outcome_tables():
    assert count_vectors(2, 3).tolist() == [[2, 0, 0], [1, 1, 0], [1, 0, 1], [0, 2, 0], [0, 1, 1], [0, 0, 2]]
    for L in range(6):
        assert count_vectors(L, 3).shape == ((L + 1) * (L + 2) // 2, 3)
        assert count_vectors(L, 2).shape == (L + 1, 2)
        keys, b = _outcomes_by_enumeration(LIK3, L)
        z = count_vectors(L, 3)
        order = [keys.index(tuple(row)) for row in z]
        np.testing.assert_allclose(outcome_matrix(LIK3, L), b[order], rtol=1e-13)
        np.testing.assert_allclose(outcome_matrix(LIK3, L).sum(axis=0), 1.0, rtol=1e-13)
    # (5.1): binomial columns beta^L ... (1-beta)^L
    beta = 0.8
    b = outcome_matrix(binary_likelihood(beta), 3)  # rows (3,0), (2,1), (1,2), (0,3) = Z = 0..3 positives
    np.testing.assert_allclose(b[:, 0], binom.pmf(np.arange(4), 3, 1 - beta), rtol=1e-13)
    np.testing.assert_allclose(b[:, 1], binom.pmf(np.arange(4), 3, beta), rtol=1e-13)


# ---------------------------------------------------------------------------
# the binary formulas of 5.2.2.5


@settings(max_examples=60, deadline=None)
@given(beta=st.floats(0.5, 1.0, exclude_min=True), pi0=st.floats(0.0, 1.0), c=st.floats(0.0, 0.2))
def test_binary_case_matches_lines_1_to_5(beta, pi0, c):
    res = sequential_decision([pi0, 1 - pi0], binary_likelihood(beta), c, max_obs=5)
    line1, line2 = pi0, 1 - pi0
    line3 = 1 - beta + c
    line4 = (1 - beta) ** 2 * pi0 + (2 * beta * (1 - beta) + (1 - beta) ** 2) * (1 - pi0) + 2 * c
    line5 = (2 * beta * (1 - beta) + (1 - beta) ** 2) * pi0 + (1 - beta) ** 2 * (1 - pi0) + 2 * c
    assert res.risk[0] == pytest.approx(min(line1, line2), abs=1e-14)
    assert res.risk[1] == pytest.approx(min(line1 + c, line2 + c, line3), abs=1e-14)
    assert res.risk[2] == pytest.approx(min(line1 + 2 * c, line2 + 2 * c, line4, line5), abs=1e-14)
    # Remark 5.2.1: for beta > 1/2 the threshold ("reasonable") rules dominate, any L
    for L in range(1, 6):
        z = np.arange(L + 1)
        thresh = [
            pi0 * binom.pmf(z[z >= v], L, 1 - beta).sum() + (1 - pi0) * binom.pmf(z[z < v], L, beta).sum() + L * c
            for v in range(L + 2)
        ]
        assert res.risk[L] == pytest.approx(min(thresh), abs=1e-13)


# ---------------------------------------------------------------------------
# invariants


def _random_batch(rng, k, n):
    pi = rng.dirichlet(np.full(k, rng.choice([0.1, 1.0, 10.0])), size=n)
    pi[: n // 10] = np.eye(k)[rng.integers(k, size=n // 10)]  # vertices
    pi[n // 10 : n // 5, 0] = 0.0  # edges
    pi /= pi.sum(axis=1, keepdims=True)
    return pi


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.sampled_from([2, 3, 4]),
    max_obs=st.integers(0, 5),
    uca=st.booleans(),
    scalar_c=st.booleans(),
)
def test_invariants_and_backends_agree(seed, k, max_obs, uca, scalar_c):
    rng = np.random.default_rng(seed)
    n = 300
    pi = _random_batch(rng, k, n)
    lik = rng.dirichlet(np.ones(k) * rng.choice([0.3, 1.0, 3.0]), size=k)
    cost = None if uca else rng.uniform(0, 2, (k, k))
    c = rng.uniform(0, 0.3) if scalar_c else rng.uniform(0, 0.3, n) * (rng.random(n) < 0.9)
    res = {b: sequential_decision(pi, lik, c, cost=cost, max_obs=max_obs, backend=b) for b in BACKENDS}
    ref = res["numpy"]
    for b in ("numba", "numba-generic"):
        np.testing.assert_allclose(res[b].risk, ref.risk, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(res[b].decision, ref.decision)
        clear = np.abs(ref.risk[:, 1:].min(axis=1, initial=np.inf) - ref.risk[:, 0]) > 1e-12
        np.testing.assert_array_equal(res[b].observe[clear], ref.observe[clear])
    r = res["numba"]
    assert r.risk.shape == (n, max_obs + 1) and r.observe.dtype == bool and r.decision.dtype == np.int64
    cvec = np.broadcast_to(c, (n,))
    for L in range(max_obs + 1):
        assert np.all(r.risk[:, L] >= L * cvec)
    if max_obs:
        np.testing.assert_array_equal(r.observe, r.risk[:, 1:].min(axis=1) < r.risk[:, 0])
    else:
        assert not r.observe.any()
    assert not r.observe[cvec >= r.risk[:, 0]].any()  # L c >= risk0 for every L >= 1
    np.testing.assert_array_equal(should_observe(pi, lik, c, cost=cost, max_obs=max_obs), r.observe)
    # the rule validated once (the simulator's per-step call) answers the same, decisions included
    want_obs, want_dec = should_observe(pi, lik, c, cost=cost, max_obs=max_obs, return_decision=True)
    got_obs, got_dec = StoppingRule(lik, cost=cost, max_obs=max_obs).should_observe(pi, c)
    np.testing.assert_array_equal(got_obs, want_obs)
    np.testing.assert_array_equal(got_dec, want_dec)
    cm = np.ones((k, k)) - np.eye(k) if cost is None else cost
    stop = pi @ cm.T
    np.testing.assert_allclose(r.risk[:, 0], stop.min(axis=1), atol=1e-15)
    # lowest index among the (numerically) tied minima
    expect = np.array([np.flatnonzero(row <= row.min() + 0.0)[0] for row in stop])
    np.testing.assert_array_equal(r.decision, expect)
    np.testing.assert_array_equal(stop_now(pi, cost)[1], expect)


def test_tie_breaking_to_lowest_index():
    res = sequential_decision([[0.5, 0.5]], binary_likelihood(0.7), 0.1)
    assert res.decision[0] == 0
    tri = sequential_decision(np.array([[0.25, 0.375, 0.375], [0.4, 0.4, 0.2]]), LIK3, 0.0, max_obs=0)
    np.testing.assert_array_equal(tri.decision, [1, 0])


def test_broadcasting_and_shapes():
    rng = np.random.default_rng(5)
    pi = rng.dirichlet([1, 1, 1], size=(4, 5))
    c = rng.uniform(0, 0.1, size=(5,))
    res = sequential_decision(pi, LIK3, c, max_obs=3)
    assert isinstance(res, SequentialDecision)
    assert res.risk.shape == (4, 5, 4) and res.observe.shape == (4, 5) and res.decision.shape == (4, 5)
    flat = sequential_decision(pi.reshape(20, 3), LIK3, np.tile(c, 4), max_obs=3)
    np.testing.assert_array_equal(res.risk.reshape(20, 4), flat.risk)
    res2 = sequential_decision(pi, LIK3, c[None, :] * np.ones((4, 1)), max_obs=3)
    np.testing.assert_array_equal(res2.risk, res.risk)
    single = sequential_decision(pi[1, 2], LIK3, c[2], max_obs=3)
    assert single.risk.shape == (4,) and single.observe.shape == () and single.decision.shape == ()
    np.testing.assert_array_equal(single.risk, res.risk[1, 2])
    empty = sequential_decision(np.zeros((0, 3)), LIK3, 0.1)
    assert empty.risk.shape == (0, 5)


def test_large_batch_spans_many_blocks():
    rng = np.random.default_rng(6)
    pi = rng.dirichlet([0.5, 0.5, 0.5], size=5000)
    a = sequential_decision(pi, LIK3, 0.02, max_obs=4)
    b = sequential_decision(pi, LIK3, 0.02, max_obs=4, backend="numpy")
    np.testing.assert_allclose(a.risk, b.risk, rtol=0, atol=1e-12)
    assert 0.05 < a.observe.mean() < 0.95


# ---------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        (([0.5, 0.6, 0.1], LIK3, 0.1), {}, "prior"),
        (([[0.5, 0.5, 0.0], [0.5, -0.1, 0.6]], LIK3, 0.1), {}, "prior"),
        (([np.nan, 0.5, 0.5], LIK3, 0.1), {}, "prior"),
        (([1.0], LIK3, 0.1), {}, "prior"),
        (([0.5, 0.5], LIK3, 0.1), {}, "likelihood"),
        (([0.5, 0.5, 0.0], LIK3 * 1.1, 0.1), {}, "likelihood"),
        (([0.5, 0.5, 0.0], LIK3[:2], 0.1), {}, "likelihood"),
        (([0.5, 0.5, 0.0], LIK3, -0.1), {}, "c_obs"),
        (([0.5, 0.5, 0.0], LIK3, np.nan), {}, "c_obs"),
        (([[0.5, 0.5, 0.0]] * 3, LIK3, [0.1, 0.2]), {}, "c_obs"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"max_obs": -1}, "max_obs"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"max_obs": 2.0}, "max_obs"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"max_obs": True}, "max_obs"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"cost": -np.ones((3, 3))}, "cost"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"cost": np.ones((2, 2))}, "cost"),
        (([0.5, 0.5, 0.0], LIK3, 0.1), {"backend": "fortran"}, "backend"),
    ],
)
def test_bad_input_raises_naming_the_parameter(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        sequential_decision(*args, **kwargs)
    if "backend" not in kwargs:
        with pytest.raises(ValueError, match=match):
            should_observe(*args, **kwargs)


def test_threshold_functions_validate():
    with pytest.raises(ValueError, match="beta"):
        binary_thresholds(1.5, 0.05)
    with pytest.raises(ValueError, match="c_obs"):
        binary_thresholds(0.8, -1.0)
    with pytest.raises(ValueError, match="max_obs"):
        binary_thresholds(0.8, 0.05, max_obs=0)
    with pytest.raises(ValueError, match="c_d1"):
        one_look_ahead_thresholds(0.6, 0.05, c_d1=-0.3)
    with pytest.raises(ValueError, match="p"):
        one_look_ahead_detection_risks(1.2, 0.6, 0.05)
    assert all(math.isnan(v) for v in binary_thresholds(0.5, 0.05))  # uninformative sensor
    assert all(math.isnan(v) for v in one_look_ahead_thresholds(0.6, 0.5))  # looking too dear


# ---------------------------------------------------------------------------
# policies


def test_sequential_policy_follows_the_rule():
    rng = np.random.default_rng(8)
    probs = _random_batch(rng, 3, 400)
    with np.errstate(divide="ignore"):
        logp = np.log(probs)
    n_obs = rng.integers(0, 3, 400)
    pol = SequentialPolicy(gamma=0.05, max_obs=4)
    J = 0.6
    ref = sequential_decision(np.exp(logp), LIK3, 0.05 * J, max_obs=4)
    wants = pol.wants(logp, LIK3, n_obs, J)
    np.testing.assert_array_equal(wants, ref.observe)
    decided, decision = pol.decide(logp, LIK3, n_obs, J)
    np.testing.assert_array_equal(decided, ~ref.observe & (n_obs > 0))
    np.testing.assert_array_equal(decision, ref.decision)
    # a never-observed cell is undecided even when its prior alone says stop
    certain = np.log(np.array([[1.0 - 2e-12, 1e-12, 1e-12]]))
    assert not pol.wants(certain, LIK3, np.array([0]), J)[0]
    assert not pol.decide(certain, LIK3, np.array([0]), J)[0][0]
    assert pol.decide(certain, LIK3, np.array([1]), J)[0][0]
    assert pol.name == "sequential"


def test_fixed_sample_policy():
    pol = FixedSamplePolicy(samples=2)
    logp = np.log(np.array([[0.2, 0.4, 0.4], [0.6, 0.3, 0.1], [0.1, 0.1, 0.8]]))
    n_obs = np.array([0, 2, 5])
    np.testing.assert_array_equal(pol.wants(logp, LIK3, n_obs, 0.3), [True, False, False])
    decided, decision = pol.decide(logp, LIK3, n_obs, 0.3)
    np.testing.assert_array_equal(decided, [False, True, True])
    np.testing.assert_array_equal(decision, [1, 0, 2])  # MAP, tie (0.4, 0.4) -> lowest index
    assert pol.name == "fixed-sample"


def test_make_policy():
    assert isinstance(make_policy("sequential", gamma=0.1), SequentialPolicy)
    assert make_policy("sequential", gamma=0.1, max_obs=2).max_obs == 2
    assert make_policy("fixed-sample", samples=3).samples == 3
    assert isinstance(make_policy("fixed_sample", samples=3), FixedSamplePolicy)
    with pytest.raises(ValueError, match="policy"):
        make_policy("greedy")
    with pytest.raises(ValueError, match="sequential"):
        make_policy("sequential", gama=0.1)
    with pytest.raises(ValueError, match="gamma"):
        SequentialPolicy(gamma=-1)
    with pytest.raises(ValueError, match="samples"):
        FixedSamplePolicy(samples=0)
    with pytest.raises(ValueError, match="cost"):
        SequentialPolicy(cost=[[0, 1], [-1, 0]])
    pol = SequentialPolicy()
    with pytest.raises(ValueError, match="n_obs"):
        pol.wants(np.log(np.full((2, 3), 1 / 3)), LIK3, np.array([0]), 0.5)
    with pytest.raises(ValueError, match="J"):
        pol.wants(np.log(np.full((2, 3), 1 / 3)), LIK3, np.array([0, 0]), -0.5)


def test_policy_evaluate_equals_wants_and_decide():
    from ssa.core.policy import FixedSamplePolicy, SequentialPolicy
    from sensors.likelihood import SEED_TERNARY_LIKELIHOOD

    rng = np.random.default_rng(5)
    p = rng.dirichlet(np.ones(3), size=500)
    logp = np.log(p)
    n_obs = rng.integers(0, 4, size=500)
    J = rng.uniform(0, 1, size=500)
    for pol in (SequentialPolicy(gamma=0.05), FixedSamplePolicy(samples=2)):
        observe, decided, decision = pol.evaluate(logp, SEED_TERNARY_LIKELIHOOD, n_obs, J)
        assert np.array_equal(observe, pol.wants(logp, SEED_TERNARY_LIKELIHOOD, n_obs, J))
        d2, c2 = pol.decide(logp, SEED_TERNARY_LIKELIHOOD, n_obs, J)
        assert np.array_equal(decided, d2) and np.array_equal(decision, c2)


# ---------------------------------------------------------------------------
# the completion criterion (seed 5.3.5.1, 5.4.3) and the J scope


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.floats(0.001, 1.0), min_size=3, max_size=3), min_size=1, max_size=30),
       st.floats(0.0, 1.0), st.floats(0.0, 1.2))
def test_completion_keeps_uncertain_cells_in_the_task_and_leaves_declarations_to_the_rule(rows, J, h_c):
    p = np.array(rows) / np.sum(rows, axis=1, keepdims=True)
    logp = np.log(p)
    n_obs = np.arange(len(p)) % 3  # some never observed
    plain = SequentialPolicy(gamma=0.05)
    done = SequentialPolicy(gamma=0.05, completion_entropy=h_c)
    look0, dec0, choice0 = plain.evaluate(logp, LIK3, n_obs, J)
    look1, dec1, choice1 = done.evaluate(logp, LIK3, n_obs, J)
    H = -(p * logp).sum(axis=1)
    np.testing.assert_array_equal(look1, look0 | (H > h_c))  # the rule's looks, plus every unfinished cell
    np.testing.assert_array_equal(dec1, dec0)  # the rule alone declares
    np.testing.assert_array_equal(choice1, choice0)
    np.testing.assert_array_equal(done.wants(logp, LIK3, n_obs, J), look1)


def test_completion_and_j_scope_are_checked_and_shown():
    assert repr(SequentialPolicy(gamma=0.05)) == \
        "SequentialPolicy(gamma=0.05, max_obs=4, cost=None)"  # unchanged: recordings of old scenarios stay the same
    assert "completion_entropy=0.02" in repr(SequentialPolicy(completion_entropy=0.02))
    assert "j_scope='field-of-regard'" in repr(SequentialPolicy(j_scope="field-of-regard"))
    with pytest.raises(ValueError, match="completion_entropy"):
        SequentialPolicy(completion_entropy=-0.1)
    with pytest.raises(ValueError, match="j_scope"):
        SequentialPolicy(j_scope="everywhere")


def test_look_ahead_is_capped_before_it_would_take_minutes():
    from ssa.core.checks import MAX_LOOKS

    with pytest.raises(ValueError, match=f"max_obs must be <= {MAX_LOOKS}"):
        sequential_decision([[0.7, 0.1, 0.2]], LIK3, 0.01, max_obs=400)
    with pytest.raises(ValueError, match="max_obs"):
        SequentialPolicy(max_obs=MAX_LOOKS + 1)
    with pytest.raises(ValueError, match="n_looks"):
        outcome_matrix(LIK3, 10_000)


def test_stopping_rule_checks_its_calls():
    from sensors.likelihood import SEED_TERNARY_LIKELIHOOD

    rule = StoppingRule(SEED_TERNARY_LIKELIHOOD)
    with pytest.raises(ValueError, match=r"prior must have shape \(n, 3\)"):
        rule.should_observe(np.full((2, 2), 0.5), 0.1)
    with pytest.raises(ValueError, match="c_obs must be finite and >= 0"):
        rule.should_observe(np.full((2, 3), 1 / 3), np.array([0.1, np.nan]))
    with pytest.raises(ValueError, match="c_obs must be finite and >= 0"):
        rule.should_observe(np.full((2, 3), 1 / 3), np.array([0.1, -1.0]))
    with pytest.raises(ValueError, match="does not broadcast"):
        rule.should_observe(np.full((2, 3), 1 / 3), np.array([0.1, 0.2, 0.3]))
    with pytest.raises(ValueError, match="prior rows"):
        rule.should_observe(np.array([[0.5, 0.5, 0.5], [1.0, 0.0, 0.0]]), 0.1)
    with pytest.raises(ValueError, match="likelihood"):
        StoppingRule(np.eye(3)[:2])
