"""numba kernels behind :mod:`ssa.decision` (validated inputs only; no checks here).

Tables (built once per call from the likelihood and the cost matrix):

- ``mc`` (Z, K, K): for every outcome z of every look count L = 1..max_obs, stacked in
  order of L, ``mc[z, i, j] = cost[i, j] * P(z | X = j)``;
- ``offsets`` (max_obs + 1,): outcomes of L looks are rows ``offsets[L-1]:offsets[L]``.

Per cell the minimum Bayes risk with L looks is
``sum_z min_i sum_j mc[z, i, j] * pi[j] + L * c_obs`` (SEED-GUIDE note 4).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _stop_now(cost, pi, idx):
    """(risk, decision) of deciding now: min / lowest argmin over i of sum_j cost[i,j] pi[j]."""
    k = pi.shape[1]
    best = np.inf
    arg = 0
    for i in range(k):
        acc = 0.0
        for j in range(k):
            acc += cost[i, j] * pi[idx, j]
        if acc < best:
            best = acc
            arg = i
    return best, arg


@njit(cache=True, inline="always")
def _outcome_min(mc, z, pi, idx):
    """min_i sum_j mc[z, i, j] * pi[idx, j]."""
    k = pi.shape[1]
    m = np.inf
    for i in range(k):
        acc = 0.0
        for j in range(k):
            acc += mc[z, i, j] * pi[idx, j]
        if acc < m:
            m = acc
    return m


@njit(cache=True, parallel=True)
def risk_table(pi, cost, mc, offsets, c_obs, risk, decision, observe):
    """Fill risk (n, max_obs+1), decision (n,), observe (n,) for priors pi (n, K)."""
    n = pi.shape[0]
    max_obs = offsets.size - 1
    for idx in prange(n):
        r0, arg = _stop_now(cost, pi, idx)
        risk[idx, 0] = r0
        decision[idx] = arg
        best = np.inf
        for L in range(1, max_obs + 1):
            s = 0.0
            for z in range(offsets[L - 1], offsets[L]):
                s += _outcome_min(mc, z, pi, idx)
            r = s + L * c_obs[idx]
            risk[idx, L] = r
            if r < best:
                best = r
        observe[idx] = best < r0


@njit(cache=True, parallel=True)
def observe_only(pi, cost, mc, offsets, c_obs, observe, decision):
    """observe (n,) and stop-now decision (n,) with the exact shortcuts of note 4.

    A look count L is skipped once L * c_obs >= risk0 (then every larger L is too),
    and the outcome sum of an L is abandoned as soon as its partial sum plus L * c_obs
    reaches risk0 (the terms are >= 0 and float addition is monotone, so the full sum
    could not get below). The first L that beats risk0 ends the search. Same
    floating-point expressions as :func:`risk_table`, so the answers agree exactly.
    """
    n = pi.shape[0]
    max_obs = offsets.size - 1
    for idx in prange(n):
        r0, arg = _stop_now(cost, pi, idx)
        decision[idx] = arg
        obs = False
        for L in range(1, max_obs + 1):
            lc = L * c_obs[idx]
            if lc >= r0:
                break
            s = 0.0
            beaten = True
            for z in range(offsets[L - 1], offsets[L]):
                s += _outcome_min(mc, z, pi, idx)
                if s + lc >= r0:
                    beaten = False
                    break
            if beaten:
                obs = True
                break
        observe[idx] = obs
