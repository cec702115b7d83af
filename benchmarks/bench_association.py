"""Association (ssa.track.association): one step of pre-gate, gate and exact GNN; and
the per-step look kernels beside it (ssa.track.values, ssa.track.allocation).

Problem: 1e4 tracks and 1e4 measurements in 64 groups (sensors), ~156 of each per group,
tracks uniform over a 500 km x 500 km box per group (mean spacing ~40 km), position
sigma 2 km, 90 % detected (noise 2 km), the rest of the measurements clutter; pre-gate
radius 20 km, chi-square gate 0.99 (dof 2), non-assignment cost = the gate per side.

Baseline measured in the same run: the plain approach, a dense per-group cost matrix of
every (track, measurement) of the group (the same reduced costs: d^2 - 2 gamma where
gated, 0 = "not assigned" elsewhere) given to scipy's linear_sum_assignment, one call per
group. Both give the same minimum total (checked).

Look kernels: position_miss_probability on 1e4 covariances against
ssa.core.estimation.uniform_miss_probability (method "exact", nested scipy quad per
track, timed on 200 and scaled); allocate on 1e5 candidates in 64 groups against a
plain loop over groups (argsort per group), with 64 and 4096 groups.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from benchmarks._timing import Result, best_time
from ssa.core.estimation import uniform_miss_probability
from ssa.track.allocation import allocate
from ssa.track.association import candidate_pairs, gate_threshold, gnn, mahalanobis2
from ssa.track.values import position_miss_probability

NOTE = "2-core machine shared with other engineers: figures are noisy"


def _world(n_tracks, n_meas, n_groups, rng):
    tg = np.sort(rng.integers(0, n_groups, n_tracks))
    tp = rng.uniform(0.0, 500.0, (n_tracks, 2)) + 42164.0  # GEO-sized coordinates [km]
    sig = 2.0
    det = rng.random(n_tracks) < 0.9
    n_det = int(det.sum())
    n_clutter = n_meas - n_det
    mp = np.concatenate([tp[det] + rng.normal(0, sig, (n_det, 2)), rng.uniform(0, 500.0, (n_clutter, 2)) + 42164.0])
    mg = np.concatenate([tg[det], rng.integers(0, n_groups, n_clutter)])
    return tp, tg, mp, mg, 2.0 * sig * sig  # S = (P + R) I, both sigma 2 km


def _pipeline(tp, tg, mp, mg, s, gam):
    ti, mi = candidate_pairs(tp, np.full(tp.shape[0], 20.0), tg, mp, mg)
    innov = mp[mi] - tp[ti]  # a stand-in (C, 2) innovation, S isotropic
    S = np.broadcast_to(np.eye(2) * s, (ti.size, 2, 2))
    d2 = mahalanobis2(innov, S, np.zeros(ti.size, dtype=bool))
    keep = d2 <= gam
    ti, mi, d2 = ti[keep], mi[keep], d2[keep]
    st, sm = gnn(ti, mi, d2, tp.shape[0], mp.shape[0], gam)
    return st, sm


def _dense_baseline(tp, tg, mp, mg, s, gam, n_groups):
    out_t, out_m = [], []
    for g in range(n_groups):
        tt = np.flatnonzero(tg == g)
        mm = np.flatnonzero(mg == g)
        if tt.size == 0 or mm.size == 0:
            continue
        d2 = ((tp[tt, None, :] - mp[None, mm, :]) ** 2).sum(axis=-1) / s
        red = np.where(d2 <= gam, d2 - 2.0 * gam, 0.0)
        r, c = linear_sum_assignment(red)
        ok = red[r, c] < 0
        out_t.append(tt[r[ok]])
        out_m.append(mm[c[ok]])
    return np.concatenate(out_t), np.concatenate(out_m)


def _total(st, sm, tp, mp, s, gam, n_t, n_m):
    d2 = ((tp[st] - mp[sm]) ** 2).sum(axis=-1) / s
    return d2.sum() + gam * (n_t - st.size) + gam * (n_m - sm.size)


def _allocate_loop(group, score, budget):
    chosen = np.zeros(group.size, dtype=bool)
    for g in range(budget.size):
        idx = np.flatnonzero(group == g)
        chosen[idx[np.argsort(-score[idx], kind="stable")[: budget[g]]]] = True
    return chosen


def _look_kernels(quick: bool) -> list[Result]:
    rng = np.random.default_rng(12)
    n = 2000 if quick else 10_000
    a = rng.normal(size=(n, 2, 2))
    P = a @ np.swapaxes(a, 1, 2) + 0.01 * np.eye(2)
    n_ref = 200
    assert np.max(np.abs(position_miss_probability(P[:n_ref], 1.0) - uniform_miss_probability(P[:n_ref], 1.0))) < 1e-8
    t_ref = best_time(lambda: uniform_miss_probability(P[:n_ref], 1.0), repeat=1, min_time=0.0) / n_ref
    t_pmp = best_time(lambda: position_miss_probability(P, 1.0), repeat=3) / n
    c = 20_000 if quick else 100_000
    alloc = []
    for g in (64, 4096):
        group = rng.integers(0, g, c)
        score = rng.normal(size=c)
        budget = rng.integers(1, 20, g)
        assert np.array_equal(allocate(group, score, budget), _allocate_loop(group, score, budget))
        t_loop = best_time(lambda: _allocate_loop(group, score, budget), repeat=3)  # noqa: B023
        t_alloc = best_time(lambda: allocate(group, score, budget), repeat=3)  # noqa: B023
        alloc.append(
            Result(
                name=f"allocate (risk): {c} candidates, {g} groups",
                value=t_alloc * 1e3,
                unit="ms/call",
                baseline=t_loop * 1e3,
                baseline_name="loop over groups, argsort each",
                note="same choice; " + NOTE,
            )
        )
    return [
        Result(
            name=f"position_miss_probability: {n} tracks",
            value=t_pmp * 1e6,
            unit="us/track",
            baseline=t_ref * 1e6,
            baseline_name="core uniform_miss_probability exact (200 tracks, scaled)",
            note="agree within 1e-8; " + NOTE,
        ),
        *alloc,
    ]


def run(quick: bool) -> list[Result]:
    rng = np.random.default_rng(11)
    n, n_groups = (2000, 16) if quick else (10_000, 64)
    tp, tg, mp, mg, s = _world(n, n, n_groups, rng)
    gam = gate_threshold(0.99, 2)
    st, sm = _pipeline(tp, tg, mp, mg, s, gam)
    bt, bm = _dense_baseline(tp, tg, mp, mg, s, gam, n_groups)
    a = _total(st, sm, tp, mp, s, gam, n, n)
    b = _total(bt, bm, tp, mp, s, gam, n, n)
    assert abs(a - b) <= 1e-6 * max(1.0, abs(b)), (a, b)
    t_base = best_time(lambda: _dense_baseline(tp, tg, mp, mg, s, gam, n_groups), repeat=3)
    t_all = best_time(lambda: _pipeline(tp, tg, mp, mg, s, gam), repeat=5)
    ti, mi = candidate_pairs(tp, np.full(n, 20.0), tg, mp, mg)
    t_pre = best_time(lambda: candidate_pairs(tp, np.full(n, 20.0), tg, mp, mg), repeat=5)
    d2 = ((tp[ti] - mp[mi]) ** 2).sum(axis=-1) / s
    keep = d2 <= gam
    t_gnn = best_time(lambda: gnn(ti[keep], mi[keep], d2[keep], n, n, gam), repeat=5)
    size = f"{n} tracks x {n} meas, {n_groups} groups"
    return [
        Result(
            name=f"association step: {size}",
            value=t_all * 1e3,
            unit="ms/step",
            baseline=t_base * 1e3,
            baseline_name="dense per-group linear_sum_assignment",
            note=f"{st.size} assigned, {int(keep.sum())} gated of {ti.size} candidate pairs; same total; " + NOTE,
        ),
        Result(name=f"  candidate_pairs (cKDTree): {size}", value=t_pre * 1e3, unit="ms/call"),
        Result(name=f"  gnn (components + LSA): {size}", value=t_gnn * 1e3, unit="ms/call"),
        *_look_kernels(quick),
    ]
