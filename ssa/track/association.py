"""Measurement-to-track association: a coarse pre-gate, the chi-square gate and global
nearest neighbour (GNN) assignment (Wang (2011) chapter 7 future work applied to SSA;
the seed assumes one object per cell, seed 5.4.2, and needs no association).

Pipeline for one step (all arrays over pairs, no loop over tracks):

1. :func:`candidate_pairs` -- pairs (track, measurement) of the same group (sensor)
   whose positions [km] are within the track's radius [km]: one cKDTree query.
2. :func:`mahalanobis2` -- d^2 = nu^T S^-1 nu of each candidate's innovation; angles-only
   (bearing-only) rows use the bearing component only (dof 1).
3. :func:`gate_threshold` -- gamma = chi2.ppf(prob, dof); keep pairs with d^2 <= gamma.
4. :func:`gnn` -- the exact minimum-cost one-to-one partial assignment over the gated
   pairs, with a cost for every track and every measurement left unassigned.
"""

from __future__ import annotations

import itertools

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree
from scipy.stats import chi2

__all__ = ["candidate_pairs", "gate_threshold", "gnn", "mahalanobis2"]

_EMPTY = np.zeros(0, dtype=np.int64)


def _points(name, a, n=None):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2 or (n is not None and a.shape[0] != n):
        want = "(N, 2)" if n is None else f"({n}, 2)"
        raise ValueError(f"{name} must have shape {want}; got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _groups(name, g, n):
    g = np.asarray(g)
    if g.shape != (n,) or (n and not np.issubdtype(g.dtype, np.integer)):
        raise ValueError(f"{name} must be an integer array of shape ({n},); got {g.dtype} {g.shape}")
    return g.astype(np.int64, copy=False)


def candidate_pairs(track_pos, track_radius, track_group, meas_pos, meas_group):
    """Candidate (track, measurement) pairs: same group, |track_pos - meas_pos| <= radius.

    Parameters
    ----------
    track_pos : (T, 2) predicted track positions [km] (any planar frame, the same as
        ``meas_pos``'s; ECI in ssa.track).
    track_radius : (T,) pre-gate radius per track [km], finite, >= 0 (e.g. a few sigma
        of the predicted position plus the measurement's position error).
    track_group : (T,) int, the group (sensor) each track belongs to.
    meas_pos : (M, 2) measurement positions [km] (finite; an angles-only measurement is
        placed by the caller, e.g. at the track's predicted range along the bearing).
    meas_group : (M,) int, the group (sensor) of each measurement.

    Returns
    -------
    (ti (C,), mi (C,)) int64, sorted by track then measurement. Pairs never mix groups.

    One cKDTree over 3-D points (x, y, group * offset) with offset > 2 max(radius) + 1,
    so points of different groups are farther apart than any radius; one
    ``query_ball_point`` with a per-track radius answers every group at once.
    """
    tp = _points("track_pos", track_pos)
    t = tp.shape[0]
    rad = np.asarray(track_radius, dtype=np.float64)
    if rad.shape != (t,) or not np.all(np.isfinite(rad)) or np.any(rad < 0):
        raise ValueError(f"track_radius must be finite, >= 0, of shape ({t},); got shape {rad.shape}")
    tg = _groups("track_group", track_group, t)
    mp = _points("meas_pos", meas_pos)
    m = mp.shape[0]
    mg = _groups("meas_group", meas_group, m)
    if t == 0 or m == 0:
        return _EMPTY.copy(), _EMPTY.copy()
    offset = 2.0 * float(rad.max()) + 1.0
    g0 = min(int(tg.min()), int(mg.min()))  # small third coordinates: no precision lost
    tree = cKDTree(np.column_stack([mp, (mg - g0) * offset]))
    hits = tree.query_ball_point(np.column_stack([tp, (tg - g0) * offset]), rad, return_sorted=False)
    counts = np.fromiter(map(len, hits), dtype=np.int64, count=t)
    total = int(counts.sum())
    ti = np.repeat(np.arange(t, dtype=np.int64), counts)
    mi = np.fromiter((j for h in hits for j in h), dtype=np.int64, count=total)
    same = tg[ti] == mg[mi]  # guaranteed by the offset; kept as a cheap guard
    ti, mi = ti[same], mi[same]
    order = np.lexsort((mi, ti))
    return ti[order], mi[order]


def mahalanobis2(innov, S, bearing_only) -> np.ndarray:
    """Squared Mahalanobis distance d^2 = nu^T S^-1 nu per pair (C,), dimensionless.

    ``innov`` (C, 2) innovations [km, rad] (range, bearing; bearing wrapped by the
    caller); ``S`` (C, 2, 2) innovation covariances [km^2, km rad, rad^2];
    ``bearing_only`` (C,) bool: those rows use the bearing part only,
    d^2 = nu_b^2 / S[1, 1] (dof 1; their range entries may be NaN). ValueError for a
    covariance that is not positive definite where it is used.
    """
    nu = np.asarray(innov, dtype=np.float64)
    s = np.asarray(S, dtype=np.float64)
    bo = np.asarray(bearing_only, dtype=bool)
    c = nu.shape[0] if nu.ndim == 2 else -1
    if nu.shape != (c, 2) or s.shape != (c, 2, 2) or bo.shape != (c,):
        raise ValueError(f"innov (C, 2), S (C, 2, 2), bearing_only (C,) expected; got {nu.shape}, {s.shape}, {bo.shape}")
    b, sbb = nu[:, 1], s[:, 1, 1]
    r = np.where(bo, 0.0, nu[:, 0])
    srr = np.where(bo, 1.0, s[:, 0, 0])
    srb = np.where(bo, 0.0, 0.5 * (s[:, 0, 1] + s[:, 1, 0]))
    det = srr * sbb - srb * srb
    ok = (sbb > 0) & (srr > 0) & (det > 0)
    if not np.all(ok):
        raise ValueError(f"S must be positive definite (bearing block for bearing_only rows); row {int(np.argmin(ok))} is not")
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(r))):
        raise ValueError("innov must be finite (the range entry may be NaN on bearing_only rows only)")
    return (sbb * r * r - 2.0 * srb * r * b + srr * b * b) / det


def gate_threshold(prob, dof):
    """Chi-square gate gamma = chi2.ppf(prob, dof): a true pair's d^2 is <= gamma with
    probability ``prob`` (0 < prob < 1); ``dof`` int 1 (bearing only) or 2, broadcasts."""
    p = np.asarray(prob, dtype=np.float64)
    k = np.asarray(dof)
    if not np.all((p > 0) & (p < 1)):
        raise ValueError(f"prob must lie in (0, 1); got {prob!r}")
    if not np.issubdtype(k.dtype, np.integer) or np.any(k < 1):
        raise ValueError(f"dof must be an integer >= 1; got {dof!r}")
    out = chi2.ppf(p, k)
    return float(out) if out.ndim == 0 else out


def _miss(name, v, n):
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite scalar or shape ({n},); got {v!r}" if a.size < 8 else f"{name} must be finite, shape ({n},)")
    return a


def gnn(ti, mi, cost, n_tracks: int, n_meas: int, miss_cost, meas_miss_cost=None):
    """Global nearest neighbour: the exact minimum-cost one-to-one partial assignment.

    Formulation. Over the candidate pairs (ti, mi) with ``cost`` (C,) (e.g. the d^2 of
    :func:`mahalanobis2` of the gated pairs), choose a set A of pairs, no track and no
    measurement twice, minimising

        sum_{(t, m) in A} cost[t, m] + sum_{t unassigned} a_t + sum_{m unassigned} b_m

    with a = ``miss_cost`` (scalar or (n_tracks,)) and b = ``meas_miss_cost`` (scalar or
    (n_meas,); default: the scalar ``miss_cost``). The standard choice is the gate
    threshold gamma on each side: a pair inside the gate (cost <= gamma) then costs less
    than the 2 gamma of leaving both its track and measurement unassigned, so it is only
    ever left out for a cheaper competing pair. With sensors of different dof (radar 2,
    angles-only 1) pass per-element arrays, gamma of each track's and each measurement's
    sensor (a component never spans two groups, so each sees one gamma). Equivalently A minimises the sum of the
    reduced costs r = cost - a_t - b_m over matchings; pairs with r >= 0 are never worth
    taking (ties -> unassigned) and are dropped first.

    Solved exactly per connected component of the bipartite graph of the pairs with
    r < 0 (:func:`components`, union-find): in a component with one track or
    one measurement (a single pair included) its least r is taken; every other component
    is a small dense matrix holding r on its pairs and 0 elsewhere (0 = "not assigned"),
    solved as an assignment problem whose entries with r < 0 are kept: any partial
    matching extends to a full assignment with zeros, so the minimum is the same.
    Components up to 3 x 3 (most of the rest) are solved together by evaluating the 6
    permutations of their padded 3 x 3 matrices; larger ones by
    scipy.optimize.linear_sum_assignment, one call each. Duplicate pairs keep their
    least cost.

    Returns (ti_sel, mi_sel) int64 arrays of the chosen pairs, sorted by track.
    """
    t = int(n_tracks)
    m = int(n_meas)
    ti = np.asarray(ti)
    mi = np.asarray(mi)
    c = np.asarray(cost, dtype=np.float64)
    n = c.shape[0] if c.ndim == 1 else -1
    if ti.shape != (n,) or mi.shape != (n,):
        raise ValueError(f"ti, mi and cost must have the same shape (C,); got {ti.shape}, {mi.shape}, {c.shape}")
    if n and not (np.issubdtype(ti.dtype, np.integer) and np.issubdtype(mi.dtype, np.integer)):
        raise ValueError("ti and mi must be integer arrays")
    if n and (ti.min() < 0 or ti.max() >= t or mi.min() < 0 or mi.max() >= m):
        raise ValueError(f"ti must lie in [0, {t}) and mi in [0, {m})")
    if not np.all(np.isfinite(c)):
        raise ValueError("cost must be finite")
    a = _miss("miss_cost", miss_cost, t)
    if meas_miss_cost is None:
        if np.ndim(miss_cost) != 0:
            raise ValueError("meas_miss_cost is required when miss_cost is an array")
        meas_miss_cost = miss_cost
    b = _miss("meas_miss_cost", meas_miss_cost, m)
    ti = ti.astype(np.int64, copy=False)
    mi = mi.astype(np.int64, copy=False)
    r = c - a[ti] - b[mi]
    keep = r < 0
    ti, mi, r = ti[keep], mi[keep], r[keep]
    if ti.size == 0:
        return _EMPTY.copy(), _EMPTY.copy()
    # duplicates: keep the least reduced cost of each (track, measurement)
    order = np.lexsort((r, mi, ti))
    ti, mi, r = ti[order], mi[order], r[order]
    first = np.ones(ti.size, dtype=bool)
    first[1:] = (ti[1:] != ti[:-1]) | (mi[1:] != mi[:-1])
    ti, mi, r = ti[first], mi[first], r[first]
    # components over the nodes touched by a pair: tracks 0..t-1, measurements t..t+m-1
    nodes = np.unique(np.concatenate([ti, t + mi]))
    u = np.searchsorted(nodes, ti)
    v = np.searchsorted(nodes, t + mi)
    nn = nodes.size
    label = components(u, v, nn)
    comp = label[u]
    n_comp = int(label.max()) + 1
    is_track = nodes < t
    tracks_per = np.bincount(label[is_track], minlength=n_comp)
    meas_per = np.bincount(label[~is_track], minlength=n_comp)
    # a star (one track or one measurement, e.g. a single pair): at most one of its pairs
    # can be chosen, so its least reduced cost (< 0) is the optimum
    star = (tracks_per[comp] == 1) | (meas_per[comp] == 1)
    o = np.flatnonzero(star)
    o = o[np.lexsort((r[o], comp[o]))]
    head = np.ones(o.size, dtype=bool)
    head[1:] = comp[o[1:]] != comp[o[:-1]]
    sel_t = [ti[o[head]]]
    sel_m = [mi[o[head]]]
    multi = ~star
    if multi.any():
        local = _local_index(label, is_track)
        small = multi & (tracks_per[comp] <= _SMALL) & (meas_per[comp] <= _SMALL)
        big = multi & ~small
        for mask, solve in ((small, _solve_small), (big, _solve_each)):
            if mask.any():
                k = np.flatnonzero(mask)[solve(comp[mask], local[u[mask]], local[v[mask]], r[mask])]
                sel_t.append(ti[k])
                sel_m.append(mi[k])
    st = np.concatenate(sel_t)
    sm = np.concatenate(sel_m)
    o = np.argsort(st, kind="stable")
    return st[o], sm[o]


@njit(cache=True, inline="always")
def _root(parent, a):
    """The root of node a in the union-find forest ``parent``, halving the path on the way."""
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True)
def components(u, v, n):
    """Connected components of the undirected graph on nodes 0..n-1 with edges (u[i], v[i]):
    label (n,) int64 in 0..n_comp-1, numbered in order of each component's smallest node
    (union-find with path halving; one pass over the edges, one over the nodes)."""
    parent = np.arange(n)
    for i in range(u.size):
        a = _root(parent, u[i])
        b = _root(parent, v[i])
        if a < b:
            parent[b] = a
        elif b < a:
            parent[a] = b
    label = np.empty(n, dtype=np.int64)
    n_comp = 0
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        if r == i:
            label[i] = n_comp
            n_comp += 1
        else:
            label[i] = label[r]
    return label


_SMALL = 3  # components up to 3 x 3 are solved by enumerating the 3! permutations at once
_PERMS = np.array(list(itertools.permutations(range(_SMALL))), dtype=np.int64)


def _local_index(label, is_track):
    """Row (track) or column (measurement) index of every node inside its component."""
    local = np.empty(label.size, dtype=np.int64)
    for side in (is_track, ~is_track):
        idx = np.flatnonzero(side)
        o = idx[np.argsort(label[idx], kind="stable")]
        lab = label[o]
        local[o] = np.arange(o.size) - np.searchsorted(lab, lab, side="left")
    return local


def _solve_small(comp, row, col, r):
    """Components of at most 3 tracks x 3 measurements, all at once: pad each to a 3 x 3
    matrix (0 = not assigned), evaluate the 6 permutations, keep the best one's pairs
    with r < 0. Returns the indices of the chosen pairs into the given ones."""
    uc, ci = np.unique(comp, return_inverse=True)
    n = uc.size
    dense = np.zeros((n, _SMALL, _SMALL))
    dense[ci, row, col] = r
    pair = np.full((n, _SMALL, _SMALL), -1, dtype=np.int64)
    pair[ci, row, col] = np.arange(r.size)
    ar = np.arange(_SMALL)
    best = np.argmin(dense[:, ar[None, :], _PERMS].sum(axis=-1), axis=1)  # (n,)
    cols = _PERMS[best]  # (n, 3)
    val = dense[np.arange(n)[:, None], ar[None, :], cols]
    chosen = pair[np.arange(n)[:, None], ar[None, :], cols][val < 0]
    return chosen


def _solve_each(comp, row, col, r):
    """Larger components: one scipy linear_sum_assignment each, on its dense matrix
    (0 = not assigned); the indices of the chosen pairs (r < 0) into the given ones."""
    o = np.argsort(comp, kind="stable")
    cs = comp[o]
    bounds = np.flatnonzero(np.diff(cs)) + 1
    out = []
    for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, cs.size]):
        k = o[lo:hi]
        dense = np.zeros((int(row[k].max()) + 1, int(col[k].max()) + 1))
        pair = np.full(dense.shape, -1, dtype=np.int64)
        dense[row[k], col[k]] = r[k]
        pair[row[k], col[k]] = k
        rr, cc = linear_sum_assignment(dense)
        good = dense[rr, cc] < 0
        out.append(pair[rr[good], cc[good]])
    chosen = np.concatenate(out) if out else _EMPTY
    return chosen
