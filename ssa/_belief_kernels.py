"""numba kernels behind :mod:`ssa.belief` (validated inputs only; no checks here).

Duplicates (several observations of one cell in one update) are handled without
atomics: the parallel scatter partitions the *cells* into one contiguous range per
thread and every thread scans all observations, applying only those that fall in its
range, in observation order. So each cell is written by exactly one thread and the
additions happen in the same order as ``np.add.at`` (bit-identical sums).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

# Below this ratio of observations to cells, sorting the touched cells beats a
# full-map marker scan.
_SERIAL_RATIO = 1.0 / 8.0


@njit(cache=True)
def first_out_of_range(cells, n, values, k, sensor, s):
    """Index of the first observation with an index outside its range, or -1."""
    for m in range(cells.size):
        if (
            cells[m] < 0
            or cells[m] >= n
            or values[m] < 0
            or values[m] >= k
            or sensor[m] < 0
            or sensor[m] >= s
        ):
            return m
    return -1


# exp(-40) < 2**-57: a term this small cannot change a sum that already holds the
# row's maximum term exp(0) = 1, so it is skipped (saves exp calls, and avoids the slow
# subnormal range of exp for long-converged cells).
_NEGLIGIBLE = -40.0


@njit(cache=True, inline="always")
def _renormalise_row(logp, c):
    """Subtract the logsumexp of row c in place; return 1 if the row was all -inf."""
    k = logp.shape[1]
    mx = logp[c, 0]
    for j in range(1, k):
        if logp[c, j] > mx:
            mx = logp[c, j]
    if mx == -np.inf:
        for j in range(k):
            logp[c, j] = np.nan
        return 1
    acc = 0.0
    for j in range(k):
        d = logp[c, j] - mx
        if d == 0.0:
            acc += 1.0
        elif d > _NEGLIGIBLE:
            acc += np.exp(d)
    lacc = np.log(acc)
    for j in range(k):
        logp[c, j] = (logp[c, j] - mx) - lacc
    return 0


@njit(cache=True)
def _serial(logp, cells, values, ll, sensor):
    k = logp.shape[1]
    for m in range(cells.size):
        c = cells[m]
        s = sensor[m]
        y = values[m]
        for j in range(k):
            logp[c, j] += ll[s, j, y]
    touched = np.unique(cells).astype(np.int64)
    n_bad = 0
    for i in range(touched.size):
        n_bad += _renormalise_row(logp, touched[i])
    return touched, n_bad


@njit(cache=True, parallel=True)
def _parallel(logp, cells, values, ll, sensor, n_parts):
    """Range-partitioned scatter + renormalise; returns (touched, n_impossible)."""
    n, k = logp.shape
    n_obs = cells.size
    mark = np.zeros(n, dtype=np.uint8)
    counts = np.zeros(n_parts, dtype=np.int64)
    bad = np.zeros(n_parts, dtype=np.int64)
    for t in prange(n_parts):
        lo = t * n // n_parts
        hi = (t + 1) * n // n_parts
        for m in range(n_obs):
            c = cells[m]
            if c >= lo and c < hi:
                s = sensor[m]
                y = values[m]
                for j in range(k):
                    logp[c, j] += ll[s, j, y]
                mark[c] = 1
        cnt = 0
        nb = 0
        for c in range(lo, hi):
            if mark[c]:
                cnt += 1
                nb += _renormalise_row(logp, c)
        counts[t] = cnt
        bad[t] = nb
    offsets = np.zeros(n_parts + 1, dtype=np.int64)
    for t in range(n_parts):
        offsets[t + 1] = offsets[t] + counts[t]
    touched = np.empty(offsets[n_parts], dtype=np.int64)
    for t in prange(n_parts):
        lo = t * n // n_parts
        hi = (t + 1) * n // n_parts
        i = offsets[t]
        for c in range(lo, hi):
            if mark[c]:
                touched[i] = c
                i += 1
    return touched, bad.sum()


def fused_update(logp, cells, values, ll, sensor):
    """Apply validated observations in place; return (sorted unique touched cells, n_impossible)."""
    n = logp.shape[0]
    n_threads = numba.get_num_threads()
    if cells.size < _SERIAL_RATIO * n or n_threads == 1:
        return _serial(logp, cells, values, ll, sensor)
    return _parallel(logp, cells, values, ll, sensor, n_threads)
