"""Look allocation: which candidates (tracks to measure, cells to search) each sensor
looks at this step, under a per-sensor budget of looks (seed 6.4-6.5: risk-based sensor
management; its one look per step generalised to a budget per group).

A candidate is one (sensor, target) pair with a score, e.g. the risk one look saves,
:func:`ssa.track.values.track_look_value` for a track or
:func:`ssa.track.values.ternary_look_value` for a search cell. Groups are sensors.
"""

from __future__ import annotations

import numpy as np

from ssa.core.checks import check_int

__all__ = ["METHODS", "allocate"]

METHODS = ("risk", "round-robin")


def allocate(group, score, budget, method: str = "risk", offset: int = 0) -> np.ndarray:
    """The chosen candidates (C,) bool: at most ``budget[g]`` per group g.

    Parameters
    ----------
    group : (C,) int in [0, G), the group (sensor) of each candidate.
    score : (C,) float, finite: the value of looking at each candidate (larger is
        better; e.g. r0 - r1, the risk a look saves). Ignored by "round-robin".
    budget : (G,) int, looks per group this step; a negative value (or any value >= the
        group's candidate count) means unlimited: every candidate of the group is chosen.
        A scalar applies to every group present.
    method : "risk" -- per group, the ``budget`` candidates with the highest score, ties
        to the lowest index. "round-robin" -- per group, ``budget`` candidates taken
        cyclically in candidate (index) order, starting at position
        (offset * budget) mod n_g of the group's n_g candidates; so successive offsets
        (step numbers) 0, 1, 2, ... sweep the group's candidates in turn.
    offset : int >= 0, the round-robin step counter.

    What "risk" optimises. With additive, independent look values s_i (the total risk
    after the step is sum_i r0_i - sum_{i chosen} s_i), it chooses, in every group, a
    subset of size exactly min(budget, n_g) with the largest total score, hence the least
    total risk among subsets of that size; when every score is >= 0 it also has the
    largest total among all subsets of size <= budget. To leave looks unspent rather
    than take a look of negative value, drop the candidates with score <= 0 first
    (tests/track/test_allocation.py checks both statements by enumerating every subset).

    Vectorised: candidates ordered by (group, -score, index) -- an argsort of -score
    (ties re-ordered by index, only when there are ties), then a stable argsort by
    group -- the rank within the group from a searchsorted on the sorted groups; no loop
    over candidates or groups.
    """
    g = np.asarray(group)
    c = g.shape[0] if g.ndim == 1 else -1
    if g.ndim != 1 or (c and not np.issubdtype(g.dtype, np.integer)):
        raise ValueError(f"group must be a 1-D integer array; got {g.dtype} {g.shape}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    off = check_int("offset", offset, 0)
    b = np.asarray(budget)
    if not (b.ndim == 0 or b.ndim == 1) or (b.size and not np.issubdtype(b.dtype, np.integer)):
        raise ValueError(f"budget must be an integer or a 1-D integer array; got {budget!r}")
    g = g.astype(np.int64, copy=False)
    if c and g.min() < 0:
        raise ValueError(f"group must be >= 0; got minimum {int(g.min())}")
    if b.ndim == 0:
        b = np.full(int(g.max()) + 1 if c else 0, int(b), dtype=np.int64)
    elif c and g.max() >= b.shape[0]:
        raise ValueError(f"group {int(g.max())} has no budget: budget has {b.shape[0]} entries")
    b = b.astype(np.int64, copy=False)
    if method == "risk":
        s = np.asarray(score, dtype=np.float64)
        if s.shape != (c,) or not np.all(np.isfinite(s)):
            raise ValueError(f"score must be finite with shape ({c},); got shape {s.shape}")
    chosen = np.zeros(c, dtype=bool)
    if c == 0:
        return chosen
    idx = np.arange(c)
    if method == "risk":
        order = _by_score(s)  # descending score, ties to the lowest index
        order = order[_stable_argsort(g[order], b.shape[0])]
    else:
        order = _stable_argsort(g, b.shape[0])  # candidate (index) order within each group
    gs = g[order]
    start = np.searchsorted(gs, gs, side="left")
    rank = idx - start  # position of order[k] within its group
    bg = b[gs]
    unlimited = bg < 0
    if method == "risk":
        take = unlimited | (rank < bg)
    else:
        n_g = np.searchsorted(gs, gs, side="right") - start
        bmod = np.where(unlimited, 0, bg) % n_g
        first = ((off % n_g) * bmod) % n_g
        take = unlimited | (bg >= n_g) | ((rank - first) % n_g < bg)
    chosen[order] = take
    return chosen


def _by_score(s):
    """Indices by descending score, equal scores by ascending index (what a stable sort
    gives) from an unstable quicksort of -s, with a lexsort only where scores tie."""
    o = np.argsort(-s)
    v = s[o]
    if v.size > 1 and np.any(v[1:] == v[:-1]):
        o = np.lexsort((np.arange(s.size), -s))
    return o


def _stable_argsort(g, n_groups):
    """Stable argsort of group indices in [0, n_groups): int16 (radix sort) when it fits."""
    if n_groups <= np.iinfo(np.int16).max:
        g = g.astype(np.int16)
    elif n_groups <= np.iinfo(np.int32).max:
        g = g.astype(np.int32)
    return np.argsort(g, kind="stable")
