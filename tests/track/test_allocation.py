"""Look allocation (ssa.track.allocation): per-group budgets, risk and round-robin."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssa.track.allocation import allocate


def _round_robin_reference(group, budget, offset):
    chosen = np.zeros(len(group), dtype=bool)
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        n, b = members.size, int(budget[g])
        if b < 0 or b >= n:
            chosen[members] = True
            continue
        start = (offset * b) % n
        for k in range(b):
            chosen[members[(start + k) % n]] = True
    return chosen


def _best_total(scores, size_ok):
    best = -np.inf
    for k in range(len(scores) + 1):
        if size_ok(k):
            for sub in itertools.combinations(range(len(scores)), k):
                best = max(best, float(sum(scores[i] for i in sub)))
    return best


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 9), st.integers(1, 3), st.integers(0, 10**6), st.booleans())
def test_risk_maximises_the_total_score_subset_enumeration(n, n_groups, seed, nonnegative):
    rng = np.random.default_rng(seed)
    group = rng.integers(0, n_groups, n)
    score = np.round(rng.normal(size=n), 1)  # rounding: exact ties
    if nonnegative:
        score = np.abs(score)
    budget = rng.integers(-1, 4, n_groups)
    chosen = allocate(group, score, budget)
    for g in range(n_groups):
        m = group == g
        s = score[m]
        b = int(budget[g])
        cap = s.size if b < 0 else min(b, s.size)
        assert chosen[m].sum() == cap
        got = float(score[m & chosen].sum())
        # exactly min(budget, n_g) looks: the largest total of that size
        assert got == pytest.approx(_best_total(s, lambda k, cap=cap: k == cap), abs=1e-9)
        if nonnegative:  # and then the largest total of any size <= budget
            assert got == pytest.approx(_best_total(s, lambda k, cap=cap: k <= cap), abs=1e-9)


def test_risk_ties_go_to_the_lowest_index_and_groups_are_independent():
    group = np.array([1, 0, 1, 1, 0, 1])
    score = np.array([2.0, 5.0, 3.0, 3.0, 5.0, 3.0])
    assert allocate(group, score, np.array([1, 2])).tolist() == [False, True, True, True, False, False]
    assert allocate(group, score, np.array([0, -1])).tolist() == [True, False, True, True, False, True]
    assert allocate(group, score, 1).tolist() == [False, True, True, False, False, False]
    # a huge budget is unlimited
    assert allocate(group, score, np.array([10**12, 10**12])).all()


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 30), st.integers(1, 4), st.integers(0, 10**6), st.integers(0, 50))
def test_round_robin_matches_a_plain_loop(n, n_groups, seed, offset):
    rng = np.random.default_rng(seed)
    group = rng.integers(0, n_groups, n)
    budget = rng.integers(-1, 6, n_groups)
    score = rng.normal(size=n)
    got = allocate(group, score, budget, method="round-robin", offset=offset)
    assert np.array_equal(got, _round_robin_reference(group, budget, offset))
    # the score is ignored
    assert np.array_equal(got, allocate(group, -score, budget, method="round-robin", offset=offset))


def test_round_robin_sweeps_every_candidate():
    group = np.zeros(5, dtype=int)
    seen = [np.flatnonzero(allocate(group, np.zeros(5), np.array([2]), "round-robin", k)).tolist() for k in range(3)]
    assert seen == [[0, 1], [2, 3], [0, 4]]
    assert allocate(group, None, np.array([2]), "round-robin", 10**15).sum() == 2  # no overflow, score unused


def test_empty_and_bad_inputs():
    assert allocate(np.zeros(0, int), np.zeros(0), np.zeros(0, int)).shape == (0,)
    assert allocate(np.zeros(0, int), np.zeros(0), 3, method="round-robin").shape == (0,)
    with pytest.raises(ValueError, match="method"):
        allocate(np.zeros(1, int), np.zeros(1), np.ones(1, int), method="greedy")
    with pytest.raises(ValueError, match="no budget"):
        allocate(np.array([0, 2]), np.zeros(2), np.ones(2, int))
    with pytest.raises(ValueError, match="score"):
        allocate(np.zeros(2, int), np.array([0.0, np.nan]), np.ones(1, int))
    with pytest.raises(ValueError, match="offset"):
        allocate(np.zeros(1, int), np.zeros(1), np.ones(1, int), offset=-1)
    with pytest.raises(ValueError, match="budget"):
        allocate(np.zeros(1, int), np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match="group"):
        allocate(np.array([-1]), np.zeros(1), np.ones(1, int))


def test_vectorised_at_scale():
    rng = np.random.default_rng(0)
    c, g = 200_000, 64
    group = rng.integers(0, g, c)
    score = rng.normal(size=c)
    budget = rng.integers(0, 50, g)
    chosen = allocate(group, score, budget)
    counts = np.bincount(group[chosen], minlength=g)
    assert np.array_equal(counts, np.minimum(budget, np.bincount(group, minlength=g)))
    # every chosen score beats every unchosen one in its group
    for k in range(0, g, 16):
        m = group == k
        if chosen[m].any() and (~chosen[m]).any():
            assert score[m & chosen].min() >= score[m & ~chosen].max()
