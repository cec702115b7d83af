"""Association kernels (ssa.track.association): pre-gate, Mahalanobis gate, exact GNN."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from ssa.track.association import candidate_pairs, gate_threshold, gnn, mahalanobis2


def _brute_pairs(tp, rad, tg, mp, mg):
    out = [(i, j) for i in range(len(tp)) for j in range(len(mp))
           if tg[i] == mg[j] and np.hypot(*(tp[i] - mp[j])) <= rad[i]]
    return sorted(out)


def test_candidate_pairs_match_brute_force_and_never_mix_groups():
    rng = np.random.default_rng(1)
    t, m = 300, 400
    tp = rng.uniform(0, 100, (t, 2))
    mp = rng.uniform(0, 100, (m, 2))
    tg = rng.integers(0, 5, t)
    mg = rng.integers(0, 5, m)
    rad = rng.uniform(0, 8, t)
    ti, mi = candidate_pairs(tp, rad, tg, mp, mg)
    assert list(zip(ti.tolist(), mi.tolist())) == _brute_pairs(tp, rad, tg, mp, mg)
    assert np.all(tg[ti] == mg[mi])
    # identical positions in different groups: never paired
    ti, mi = candidate_pairs(np.zeros((3, 2)), np.full(3, 10.0), np.arange(3), np.zeros((3, 2)), np.arange(3) + 1)
    assert list(zip(ti, mi)) == [(1, 0), (2, 1)]


def test_candidate_pairs_large_coordinates_and_negative_groups():
    tp = np.array([[42164.0, 0.0], [42164.0, 0.0]])
    mp = np.array([[42164.5, 0.0], [42165.5, 0.0]])
    ti, mi = candidate_pairs(tp, np.array([1.0, 2.0]), np.array([-3, 7]), mp, np.array([-3, 7]))
    assert ti.tolist() == [0, 1] and mi.tolist() == [0, 1]


def test_candidate_pairs_empty_and_bad_inputs():
    z2 = np.zeros((0, 2))
    zi = np.zeros(0, dtype=int)
    for args in [(z2, np.zeros(0), zi, np.ones((2, 2)), np.zeros(2, int)), (np.ones((2, 2)), np.ones(2), np.zeros(2, int), z2, zi)]:
        ti, mi = candidate_pairs(*args)
        assert ti.size == 0 and mi.size == 0 and ti.dtype == np.int64
    with pytest.raises(ValueError, match="track_radius"):
        candidate_pairs(np.ones((2, 2)), np.array([1.0, -1.0]), np.zeros(2, int), np.ones((1, 2)), np.zeros(1, int))
    with pytest.raises(ValueError, match="meas_pos"):
        candidate_pairs(np.ones((2, 2)), np.ones(2), np.zeros(2, int), np.full((1, 2), np.nan), np.zeros(1, int))
    with pytest.raises(ValueError, match="track_group"):
        candidate_pairs(np.ones((2, 2)), np.ones(2), np.zeros(2), np.ones((1, 2)), np.zeros(1, int))


def test_mahalanobis2_full_and_bearing_only():
    rng = np.random.default_rng(2)
    c = 50
    a = rng.normal(size=(c, 2, 2))
    s = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(2)
    nu = rng.normal(size=(c, 2))
    bo = rng.random(c) < 0.4
    nu[bo, 0] = np.nan
    d2 = mahalanobis2(nu, s, bo)
    for k in range(c):
        want = nu[k, 1] ** 2 / s[k, 1, 1] if bo[k] else nu[k] @ np.linalg.solve(s[k], nu[k])
        assert d2[k] == pytest.approx(want, rel=1e-12)
    with pytest.raises(ValueError, match="positive definite"):
        mahalanobis2(np.ones((1, 2)), np.zeros((1, 2, 2)), np.zeros(1, bool))
    with pytest.raises(ValueError, match="finite"):
        mahalanobis2(np.full((1, 2), np.nan), np.eye(2)[None], np.zeros(1, bool))
    assert mahalanobis2(np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0, bool)).shape == (0,)


def test_gate_threshold():
    assert gate_threshold(0.99, 2) == pytest.approx(-2 * np.log(0.01), rel=1e-12)
    assert gate_threshold(0.95, 1) == pytest.approx(1.959963984540054**2, rel=1e-12)
    assert np.allclose(gate_threshold(0.9, np.array([1, 2])), chi2.ppf(0.9, [1, 2]))
    for bad in [(0.0, 1), (1.0, 2), (0.5, 0), (0.5, 1.5)]:
        with pytest.raises(ValueError):
            gate_threshold(*bad)


def _total(ti, mi, cost_of, n_t, n_m, a, b):
    return sum(cost_of[(i, j)] for i, j in zip(ti, mi)) + a * (n_t - len(ti)) + b * (n_m - len(mi))


def _brute_min(pairs, cost_of, n_t, n_m, a, b):
    best = a * n_t + b * n_m
    for k in range(1, min(n_t, n_m) + 1):
        for sub in itertools.combinations(pairs, k):
            ts = [p[0] for p in sub]
            ms = [p[1] for p in sub]
            if len(set(ts)) == k and len(set(ms)) == k:
                best = min(best, _total(ts, ms, cost_of, n_t, n_m, a, b))
    return best


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 5), st.integers(0, 5), st.integers(0, 10**6), st.floats(0.1, 3.0), st.floats(0.0, 3.0))
def test_gnn_equals_brute_force_enumeration(n_t, n_m, seed, a, b):
    rng = np.random.default_rng(seed)
    allp = [(i, j) for i in range(n_t) for j in range(n_m)]
    keep = rng.random(len(allp)) < rng.uniform(0.2, 0.9)
    pairs = [p for p, k in zip(allp, keep) if k][:10]
    cost = rng.uniform(0, 5, len(pairs))
    if rng.random() < 0.3 and len(cost):  # exact ties
        cost = np.round(cost)
    cost_of = {p: c for p, c in zip(pairs, cost)}
    ti = np.array([p[0] for p in pairs], dtype=np.int64)
    mi = np.array([p[1] for p in pairs], dtype=np.int64)
    st_, sm = gnn(ti, mi, cost, n_t, n_m, a, b)
    assert len(set(st_.tolist())) == st_.size and len(set(sm.tolist())) == sm.size
    assert all((i, j) in cost_of for i, j in zip(st_.tolist(), sm.tolist()))
    got = _total(st_.tolist(), sm.tolist(), cost_of, n_t, n_m, a, b)
    assert got == pytest.approx(_brute_min(pairs, cost_of, n_t, n_m, a, b), abs=1e-9)


def test_gnn_per_track_miss_costs_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(40):
        n_t, n_m = 4, 5
        pairs = [(i, j) for i in range(n_t) for j in range(n_m) if rng.random() < 0.5][:10]
        cost = rng.uniform(0, 4, len(pairs))
        a = rng.uniform(0, 3, n_t)
        b = rng.uniform(0, 3, n_m)
        ti = np.array([p[0] for p in pairs], dtype=np.int64)
        mi = np.array([p[1] for p in pairs], dtype=np.int64)
        st_, sm = gnn(ti, mi, cost, n_t, n_m, a, b)
        cost_of = dict(zip(pairs, cost))
        # with per-element miss costs: total = pair costs + misses of the unassigned
        def tot(ts, ms, cost_of=cost_of, a=a, b=b):
            return sum(cost_of[p] for p in zip(ts, ms)) + a.sum() - a[list(ts)].sum() + b.sum() - b[list(ms)].sum()
        best = a.sum() + b.sum()
        for k in range(1, 5):
            for sub in itertools.combinations(pairs, k):
                ts, ms = [p[0] for p in sub], [p[1] for p in sub]
                if len(set(ts)) == k and len(set(ms)) == k:
                    best = min(best, tot(ts, ms))
        assert tot(st_.tolist(), sm.tolist()) == pytest.approx(best, abs=1e-9)


def test_gnn_gate_threshold_pair_beats_leaving_both_unassigned():
    g = gate_threshold(0.99, 2)
    # a single pair just inside the gate is taken; a competing cheaper pair wins a conflict
    st_, sm = gnn(np.array([0]), np.array([0]), np.array([g]), 1, 1, g)
    assert st_.tolist() == [0] and sm.tolist() == [0]
    st_, sm = gnn(np.array([0, 1]), np.array([0, 0]), np.array([0.5 * g, 0.1]), 2, 1, g)
    assert st_.tolist() == [1] and sm.tolist() == [0]
    # 2-2 crossing: the total is minimised, not each track's own nearest
    st_, sm = gnn(np.array([0, 0, 1]), np.array([0, 1, 0]), np.array([1.0, 2.0, 1.5]), 2, 2, 10.0)
    assert list(zip(st_, sm)) == [(0, 1), (1, 0)]
    # duplicates keep the least cost; pairs above both misses are never taken
    st_, sm = gnn(np.array([0, 0]), np.array([0, 0]), np.array([9.0, 1.0]), 1, 1, 1.0)
    assert st_.tolist() == [0]
    st_, sm = gnn(np.array([0]), np.array([0]), np.array([2.5]), 1, 1, 1.0)
    assert st_.size == 0


def test_gnn_empty_and_bad_inputs():
    e = np.zeros(0, dtype=np.int64)
    st_, sm = gnn(e, e, np.zeros(0), 0, 0, 1.0)
    assert st_.size == 0 and sm.size == 0
    st_, sm = gnn(e, e, np.zeros(0), 5, 3, 1.0)
    assert st_.size == 0
    with pytest.raises(ValueError, match="ti must lie"):
        gnn(np.array([0]), np.array([3]), np.array([1.0]), 1, 3, 1.0)
    with pytest.raises(ValueError, match="meas_miss_cost"):
        gnn(np.array([0]), np.array([0]), np.array([1.0]), 1, 1, np.ones(1))
    with pytest.raises(ValueError, match="cost must be finite"):
        gnn(np.array([0]), np.array([0]), np.array([np.nan]), 1, 1, 1.0)


def test_gnn_many_groups_against_dense_per_group_assignment():
    """The pre-gate + components path equals a dense per-group assignment (same formulation)."""
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(3)
    n_g, per = 8, 40
    tp = rng.uniform(0, 50, (n_g * per, 2))
    tg = np.repeat(np.arange(n_g), per)
    det = rng.random(tp.shape[0]) < 0.9
    mp = np.concatenate([tp[det] + rng.normal(0, 0.5, (det.sum(), 2)), rng.uniform(0, 50, (30, 2))])
    mg = np.concatenate([tg[det], rng.integers(0, n_g, 30)])
    ti, mi = candidate_pairs(tp, np.full(tp.shape[0], 2.0), tg, mp, mg)
    cost = np.sum((tp[ti] - mp[mi]) ** 2, axis=1) / 0.25
    gam = 9.21
    gate = cost <= gam
    ti, mi, cost = ti[gate], mi[gate], cost[gate]
    st_, sm = gnn(ti, mi, cost, tp.shape[0], mp.shape[0], gam)
    assert np.all(tg[st_] == mg[sm])
    key = dict(zip(zip(ti.tolist(), mi.tolist()), cost))
    got = sum(key[p] - 2 * gam for p in zip(st_.tolist(), sm.tolist()))
    want = 0.0
    for g in range(n_g):
        tt = np.flatnonzero(tg == g)
        mm = np.flatnonzero(mg == g)
        dense = np.zeros((tt.size, mm.size))
        for (i, j), c in key.items():
            if tg[i] == g:
                dense[np.searchsorted(tt, i), np.searchsorted(mm, j)] = min(c - 2 * gam, 0.0)
        r, c = linear_sum_assignment(dense)
        want += dense[r, c].sum()
    assert got == pytest.approx(want, abs=1e-9)


def _best_matching(cost, a, b):
    """Least total over all partial matchings of a dense cost matrix (NaN = no pair), by recursion."""
    n_t, n_m = cost.shape

    def rec(i, used):
        if i == n_t:
            return b * (n_m - len(used))
        best = a + rec(i + 1, used)
        for j in range(n_m):
            if j not in used and not np.isnan(cost[i, j]):
                best = min(best, cost[i, j] + rec(i + 1, used | {j}))
        return best

    return rec(0, frozenset())


@pytest.mark.parametrize("shape", [(2, 2), (3, 3), (2, 3), (4, 4), (5, 3), (6, 6)])
def test_gnn_dense_components_of_every_solver_path(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(15):
        cost = rng.uniform(0, 4, shape)
        cost[rng.random(shape) < 0.3] = np.nan
        ti, mi = np.nonzero(~np.isnan(cost))
        # two copies of the component side by side, plus a star: components are independent
        st_, sm = gnn(np.r_[ti, ti + shape[0], 2 * shape[0], 2 * shape[0]],
                      np.r_[mi, mi + shape[1], 2 * shape[1], 2 * shape[1] + 1],
                      np.r_[cost[ti, mi], cost[ti, mi], 1.0, 0.5], 2 * shape[0] + 1, 2 * shape[1] + 2, 2.0)
        key = {(i, j): c for i, j, c in zip(ti, mi, cost[ti, mi])}
        got = 0.0
        n_pairs = 0
        for i, j in zip(st_.tolist(), sm.tolist()):
            if i < 2 * shape[0]:
                got += key[(i % shape[0], j % shape[1])]
                n_pairs += 1
        got += 2.0 * (2 * shape[0] - n_pairs) + 2.0 * (2 * shape[1] - n_pairs)
        assert got == pytest.approx(2 * _best_matching(cost, 2.0, 2.0), abs=1e-9)
        assert (2 * shape[0], 2 * shape[1] + 1) in set(zip(st_.tolist(), sm.tolist()))


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 30), st.integers(0, 60), st.integers(0, 2**32 - 1))
def test_components_partition_the_graph_as_scipy_does(n, n_edges, seed):
    """The union-find labels give scipy's connected components (the same partition), numbered
    in order of each component's smallest node."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from ssa.track.association import components

    rng = np.random.default_rng(seed)
    u = rng.integers(0, n, n_edges).astype(np.int64)
    v = rng.integers(0, n, n_edges).astype(np.int64)
    label = components(u, v, n)
    _, ref = connected_components(coo_matrix((np.ones(n_edges), (u, v)), shape=(n, n)), directed=False)
    same = label[:, None] == label[None, :]
    np.testing.assert_array_equal(same, ref[:, None] == ref[None, :])
    first = [int(np.flatnonzero(label == c)[0]) for c in range(label.max() + 1)]
    assert first == sorted(first) and label.min() == 0
