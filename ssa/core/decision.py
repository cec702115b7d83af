"""Risk-based sequential decisions per cell (seed 5.2, 5.3): the exact minimum-risk rule.

Conventions (docs/design.md): K states (2: empty / object; 3: empty / F / G);
``likelihood[i, j] = P(Y = j | X = i)``; ``cost[i, j]`` = cost of deciding i when the
state is j (default: the uniform cost assignment, 0 on the diagonal, 1 off it).

The rule (docs/decision.md). For a prior pi and L looks, the minimum Bayes risk
over *all* deterministic decision rules is minimised outcome by outcome::

    r_min(L) = sum_z min_i sum_j cost[i, j] pi[j] P(z | j) + L c_obs

with z over the multinomial count vectors of L looks (5.9): L + 1 of them for K = 2,
(L+1)(L+2)/2 for K = 3. ``r_min(0) = min_i sum_j cost[i, j] pi[j]``. Observe iff
``min_{1 <= L <= max_obs} r_min(L) < r_min(0)``; otherwise stop and decide
``argmin_i sum_j cost[i, j] pi[j]`` (ties to the lowest index). See docs/decision.md.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ssa.core import decision_kernels as _kernels
from ssa.core.belief_kernels import single_threaded
from sensors.likelihood import ROW_SUM_TOL, check_distribution
from ssa.core.checks import check_cost, check_int, check_looks

__all__ = [
    "SequentialDecision",
    "sequential_decision",
    "should_observe",
    "StoppingRule",
    "stop_now",
    "outcome_matrix",
    "count_vectors",
]

_CHUNK = 1 << 15  # cells per block of the numpy reference
# Fewer cells than this are evaluated on the calling thread only (a parallel launch
# costs more than the work there, and far more when the cores are busy).
PARALLEL_MIN_CELLS = 1 << 16


class SequentialDecision(NamedTuple):
    """Result of :func:`sequential_decision` for priors of batch shape (...).

    risk : (..., max_obs + 1) float64, minimum Bayes risk with exactly L looks, L = 0..max_obs.
    observe : (...) bool, True iff min(risk[..., 1:]) < risk[..., 0].
    decision : (...) int64, the stop-now decision (lowest index on ties).
    """

    risk: np.ndarray
    observe: np.ndarray
    decision: np.ndarray


# ---------------------------------------------------------------------------
# validation


def _check_likelihood(likelihood, k=None):
    lik = np.asarray(likelihood, dtype=np.float64)
    if lik.ndim != 2 or lik.shape[0] != lik.shape[1] or lik.shape[0] < 2:
        raise ValueError(f"likelihood must be a square (K, K) matrix with K >= 2; got shape {lik.shape}")
    if k is not None and lik.shape[0] != k:
        raise ValueError(f"likelihood must be ({k}, {k}) to match the prior's K = {k}; got {lik.shape}")
    check_distribution("likelihood", lik)
    return np.ascontiguousarray(lik)


def _prepare(prior, likelihood, c_obs, cost, max_obs, check_prior=True):
    """Validate; return (pi (n, K), batch shape, likelihood, cost, c, c_step, max_obs).

    ``c`` is (1,) with ``c_step`` 0 for a scalar c_obs, else (n,) with ``c_step`` 1. With
    ``check_prior=False`` the prior rows are left to the kernel's on-the-fly check.
    """
    max_obs = check_looks("max_obs", max_obs)
    pi = np.asarray(prior, dtype=np.float64)
    if pi.ndim < 1 or pi.shape[-1] < 2:
        raise ValueError(f"prior must have shape (..., K) with K >= 2; got {pi.shape}")
    k = pi.shape[-1]
    lik = _check_likelihood(likelihood, k)
    if check_prior:
        check_distribution("prior", pi)
    cst = check_cost(cost, k)
    batch = pi.shape[:-1]
    n = int(np.prod(batch, dtype=np.int64))
    c_flat, c_step = _c_obs(c_obs, batch, n)
    return np.ascontiguousarray(pi.reshape(n, k)), batch, lik, cst, c_flat, c_step, max_obs


def _c_obs(c_obs, batch, n):
    """(c (1,) or (n,), c_step 0 or 1) from c_obs, a scalar or broadcasting to ``batch``."""
    c = np.asarray(c_obs, dtype=np.float64)
    if c.shape == batch and c.ndim == 1 and c.size > 1 and c.min() >= 0 and c.max() < np.inf:
        return c.copy(), 1  # the simulator's case: one finite c_obs >= 0 per cell (NaN fails min() >= 0)
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        bad = c[~(np.isfinite(c) & (c >= 0))]
        shown = c.tolist() if c.size <= 8 else f"{bad.size} bad entries, first {float(bad[0])!r}"
        raise ValueError(f"c_obs must be finite and >= 0; got {shown}")
    if c.size != 1:
        try:
            ok = np.broadcast_shapes(c.shape, batch) == batch
        except ValueError:
            ok = False
        if not ok:
            raise ValueError(f"c_obs of shape {c.shape} does not broadcast to the prior's batch shape {batch}")
    if c.size == 1:
        return c.reshape(1).copy(), 0
    # a fresh writable array: one kernel signature whatever the caller passed
    return np.array(np.broadcast_to(c, batch).reshape(n), dtype=np.float64), 1


def _bad_prior(pi, row, batch):
    """ValueError for prior row ``row`` of the flattened (n, K) prior."""
    where = np.unravel_index(row, batch) if batch else ()
    p = pi[row]
    if not np.all(np.isfinite(p)):
        what = "must be finite"
    elif np.any(p < 0):
        what = "must be >= 0"
    else:
        what = f"must sum to 1 within {ROW_SUM_TOL:g} (sums to {float(p.sum())!r})"
    return ValueError(f"prior rows {what}; row {tuple(int(i) for i in where)} is {p.tolist()}")


def _run(pi, batch, lik, cst, c, c_step, max_obs, settle, tables=None):
    """numba path: (risk (n, max_obs+1), observe (n,), decision (n,)); ``tables``: the
    (mc, offsets) of :func:`_tables` for (lik, cst, max_obs), when the caller holds them."""
    n, k = pi.shape
    mc, offsets = _tables(lik, cst, max_obs) if tables is None else tables
    risk = np.empty((n, max_obs + 1))
    observe = np.empty(n, dtype=np.bool_)
    decision = np.empty(n, dtype=np.int64)
    if k in (2, 3):
        kernel = _kernels.risk_table_k3 if k == 3 else _kernels.risk_table_k2
        bad = np.empty((n + _kernels._BLOCK - 1) // _kernels._BLOCK, dtype=np.int64)
        args = (pi, cst, mc, offsets, c, c_step, ROW_SUM_TOL, settle, risk, decision, observe, bad)
        if n < PARALLEL_MIN_CELLS:
            single_threaded(kernel, *args)
        else:
            kernel(*args)
        if n and bad.max() >= 0:
            raise _bad_prior(pi, int(bad[bad >= 0].min()), batch)
    else:
        check_distribution("prior", pi)
        c_full = np.array(np.broadcast_to(c, (n,))) if c_step == 0 else c
        kernel, args = (
            (_kernels.observe_only, (pi, cst, mc, offsets, c_full, observe, decision))
            if settle
            else (_kernels.risk_table, (pi, cst, mc, offsets, c_full, risk, decision, observe))
        )
        kernel(*args)
    return risk, observe, decision


# ---------------------------------------------------------------------------
# outcome tables


@lru_cache(maxsize=64)
def count_vectors(n_looks: int, k: int) -> np.ndarray:
    """All count vectors z (Z, K) int64 with z >= 0 and sum(z) = n_looks, lexicographic.

    Z = C(n_looks + K - 1, K - 1): L + 1 for K = 2, (L+1)(L+2)/2 for K = 3.
    """
    n_looks = check_looks("n_looks", n_looks)
    k = check_int("k", k, 1)

    def rec(remaining, parts):
        if parts == 1:
            yield (remaining,)
            return
        for first in range(remaining, -1, -1):
            for rest in rec(remaining - first, parts - 1):
                yield (first,) + rest

    z = np.array(list(rec(n_looks, k)), dtype=np.int64).reshape(-1, k)
    z.setflags(write=False)
    return z


def outcome_matrix(likelihood, n_looks: int) -> np.ndarray:
    """Outcome probabilities B (Z, K): B[z, j] = P(counts = z | X = j), multinomial (5.9).

    Rows follow :func:`count_vectors` (n_looks, K); columns sum to 1. For K = 2 the
    rows are (L, 0), (L-1, 1), ..., (0, L): the seed's matrix (5.1) read bottom-up.
    """
    lik = _check_likelihood(likelihood)
    n_looks = check_looks("n_looks", n_looks)
    z = count_vectors(n_looks, lik.shape[0])
    coef = np.array(
        [math.factorial(n_looks) // math.prod(math.factorial(int(v)) for v in row) for row in z],
        dtype=np.float64,
    )
    # P(z | j) = coef * prod_y lik[j, y] ** z[y]   (0 ** 0 = 1)
    with np.errstate(under="ignore"):
        powers = np.power(lik[None, :, :], z[:, None, :].astype(np.float64))  # (Z, j, y)
        return coef[:, None] * np.prod(powers, axis=-1)


_TABLE_CACHE: dict = {}
_TABLE_CACHE_SIZE = 32


def _tables(lik, cst, max_obs):
    """mc (Z_total, K, K) and offsets (max_obs + 1,) for the kernels (read-only, cached).

    The tables depend only on (likelihood, cost, max_obs); a small cache keyed by their
    bytes spares the ~0.1 ms rebuild when a simulation asks about a few cells per call.
    """
    key = (lik.tobytes(), cst.tobytes(), lik.shape[0], max_obs)
    hit = _TABLE_CACHE.get(key)
    if hit is None:
        hit = _build_tables(lik, cst, max_obs)
        for arr in hit:
            arr.setflags(write=False)
        if len(_TABLE_CACHE) >= _TABLE_CACHE_SIZE:
            _TABLE_CACHE.pop(next(iter(_TABLE_CACHE)))
        _TABLE_CACHE[key] = hit
    return hit


def _build_tables(lik, cst, max_obs):
    k = lik.shape[0]
    blocks = [outcome_matrix(lik, L) for L in range(1, max_obs + 1)]
    offsets = np.zeros(max_obs + 1, dtype=np.int64)
    if blocks:
        offsets[1:] = np.cumsum([b.shape[0] for b in blocks])
        b_all = np.concatenate(blocks)  # (Z, K)
    else:
        b_all = np.zeros((0, k))
    mc = cst[None, :, :] * b_all[:, None, :]  # mc[z, i, j] = cost[i, j] P(z | j)
    return np.ascontiguousarray(mc), offsets


# ---------------------------------------------------------------------------
# the rule


def stop_now(prior, cost=None) -> tuple[np.ndarray, np.ndarray]:
    """(risk0, decision) of deciding without further looks; prior (..., K) -> (...), (...).

    risk0 = min_i sum_j cost[i, j] prior[j]; decision = its argmin, lowest index on ties.
    """
    pi = np.asarray(prior, dtype=np.float64)
    if pi.ndim < 1 or pi.shape[-1] < 2:
        raise ValueError(f"prior must have shape (..., K) with K >= 2; got {pi.shape}")
    check_distribution("prior", pi)
    cst = check_cost(cost, pi.shape[-1])
    with np.errstate(under="ignore"):
        r = pi @ cst.T
    d = np.argmin(r, axis=-1)
    return np.take_along_axis(r, d[..., None], axis=-1)[..., 0], d.astype(np.int64)


def _risk_numpy(pi, lik, cst, c, max_obs):
    with np.errstate(under="ignore"):  # products of tiny probabilities: benign underflow
        return _risk_numpy_body(pi, lik, cst, c, max_obs)


def _risk_numpy_body(pi, lik, cst, c, max_obs):
    n = pi.shape[0]
    risk = np.empty((n, max_obs + 1))
    r0 = pi @ cst.T  # (n, i)
    decision = np.argmin(r0, axis=-1).astype(np.int64)
    risk[:, 0] = r0.min(axis=-1)
    for L in range(1, max_obs + 1):
        mc = cst[None, :, :] * outcome_matrix(lik, L)[:, None, :]  # (Z, i, j)
        for lo in range(0, n, _CHUNK):
            hi = min(n, lo + _CHUNK)
            per = np.einsum("nj,zij->nzi", pi[lo:hi], mc)  # (n, Z, i)
            risk[lo:hi, L] = per.min(axis=-1).sum(axis=-1) + L * c[lo:hi]
    if max_obs:
        observe = risk[:, 1:].min(axis=-1) < risk[:, 0]
    else:
        observe = np.zeros(n, dtype=bool)
    return risk, observe, decision


def sequential_decision(prior, likelihood, c_obs, *, cost=None, max_obs: int = 4, backend: str = "numba") -> SequentialDecision:
    """Minimum Bayes risks, observe-or-stop and stop-now decision for every cell.

    Parameters
    ----------
    prior : (..., K) state probabilities per cell (finite, >= 0, rows sum to 1 within 1e-9).
    likelihood : (K, K), ``likelihood[i, j] = P(Y = j | X = i)``.
    c_obs : observation cost, scalar or broadcastable to ``prior[..., 0]``, >= 0.
    cost : (K, K) decision costs, ``cost[i, j]`` for deciding i in state j, >= 0;
        default uniform (0 diagonal, 1 off-diagonal).
    max_obs : largest look count L considered (integer >= 0; 0 means never observe).
    backend : "numba" (parallel kernel) or "numpy" (chunked reference); same results
        to rounding.

    Returns
    -------
    SequentialDecision(risk (..., max_obs+1), observe (...) bool, decision (...) int64):
    ``risk[..., L]`` is the exact minimum over all deterministic rules based on exactly
    L looks, including ``L * c_obs``.
    """
    if backend not in ("numba", "numpy", "numba-generic"):
        raise ValueError(f"backend must be 'numba' or 'numpy'; got {backend!r}")
    pi, batch, lik, cst, c, c_step, max_obs = _prepare(
        prior, likelihood, c_obs, cost, max_obs, check_prior=backend != "numba"
    )
    if backend == "numpy":
        risk, observe, decision = _risk_numpy(pi, lik, cst, np.broadcast_to(c, pi.shape[:1]), max_obs)
    elif backend == "numba-generic":  # the any-K per-cell kernel (tested against the K = 2, 3 ones)
        risk = np.empty((pi.shape[0], max_obs + 1))
        observe = np.empty(pi.shape[0], dtype=np.bool_)
        decision = np.empty(pi.shape[0], dtype=np.int64)
        mc, offsets = _tables(lik, cst, max_obs)
        c_full = np.array(np.broadcast_to(c, pi.shape[:1]))
        _kernels.risk_table(pi, cst, mc, offsets, c_full, risk, decision, observe)
    else:
        risk, observe, decision = _run(pi, batch, lik, cst, c, c_step, max_obs, settle=False)
    return SequentialDecision(
        risk.reshape(batch + (max_obs + 1,)), observe.reshape(batch), decision.reshape(batch)
    )


def should_observe(prior, likelihood, c_obs, *, cost=None, max_obs: int = 4, return_decision: bool = False):
    """``sequential_decision(...).observe`` without filling the risk table (fast path).

    Exact, not approximate: uses r_min(L) >= L c_obs (stop the search over L once
    L c_obs >= the stop-now risk, docs/decision.md), abandons an L as soon as its
    partial outcome sum cannot beat stopping, and stops at the first L that does.
    Returns observe (...) bool, or (observe, decision) with ``return_decision``.
    """
    pi, batch, lik, cst, c, c_step, max_obs = _prepare(prior, likelihood, c_obs, cost, max_obs, check_prior=False)
    _, observe, decision = _run(pi, batch, lik, cst, c, c_step, max_obs, settle=True)
    if return_decision:
        return observe.reshape(batch), decision.reshape(batch)
    return observe.reshape(batch)


class StoppingRule:
    """:func:`should_observe` for one (likelihood, cost, max_obs), validated once: the
    simulator's per-step question "which of these cells are worth one more look?".

    ``StoppingRule(likelihood (K, K), cost=None, max_obs=4)``; then
    ``rule.should_observe(prior (n, K), c_obs)`` with c_obs a scalar or (n,) returns
    (observe (n,) bool, decision (n,) int64), equal to ``should_observe(prior, likelihood,
    c_obs, cost=cost, max_obs=max_obs, return_decision=True)``: the same kernel, and prior
    rows checked on the fly as there.
    """

    def __init__(self, likelihood, cost=None, max_obs: int = 4):
        self.max_obs = check_looks("max_obs", max_obs)
        self.likelihood = _check_likelihood(likelihood)
        self.k = self.likelihood.shape[0]
        self.cost = check_cost(cost, self.k)
        self._tables = _tables(self.likelihood, self.cost, self.max_obs)

    def should_observe(self, prior, c_obs) -> tuple[np.ndarray, np.ndarray]:
        pi = np.asarray(prior, dtype=np.float64)
        if pi.ndim != 2 or pi.shape[1] != self.k:
            raise ValueError(f"prior must have shape (n, {self.k}); got {pi.shape}")
        batch = pi.shape[:1]
        c, c_step = _c_obs(c_obs, batch, batch[0])
        _, observe, decision = _run(np.ascontiguousarray(pi), batch, self.likelihood, self.cost, c, c_step,
                                    self.max_obs, settle=True, tables=self._tables)
        return observe, decision


