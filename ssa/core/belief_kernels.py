"""numba kernels behind :mod:`ssa.core.belief` (validated inputs only; no checks here).

Duplicates (several observations of one cell in one update) are handled without
atomics: the parallel scatter partitions the *cells* into one contiguous range per
thread and every thread scans all observations, applying only those that fall in its
range, in observation order. So each cell is written by exactly one thread and the
additions happen in the same order as ``np.add.at`` (bit-identical sums).

Renormalisation (subtracting each touched row's logsumexp) works on blocks of
touched cells copied to contiguous scratch arrays, with branch-free ``exp`` and
``log`` (:func:`exp_neg`, :func:`log_small`, both within 2 ulp of libm on their
ranges, tested) so that the loops vectorise; libm's scalar exp/log would cost about
four times as much per cell.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from orbits.parallel import one_thread

# Below this ratio of observations to cells, sorting the touched cells beats a
# full-map marker scan.
_SERIAL_RATIO = 1.0 / 8.0
_SORT_MAX = 1024  # ... and always below this many observations
_BLOCK = 256
# exp(-40) < 2**-57: a term this small cannot change a sum that already holds the
# row's maximum term exp(0) = 1, so it counts as 0 (also keeps exp_neg in range).
_NEGLIGIBLE = -40.0
# log_small covers [1, 12): the row sums of K <= 11 states.
MAX_K_FAST_LOG = 11

_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
# Only fused multiply-add contraction (no other fast-math licence: NaN/inf semantics
# and operation order are kept); it speeds the polynomials up by about 1.5x.
_CONTRACT = {"contract"}


@njit(cache=True, inline="always", error_model="numpy")
def exp_neg(d):
    """exp(d) for -40 <= d <= 0, branch-free (vectorisable); exp(0) = 1 exactly.

    d = k ln2 + r with |r| <= ln2 / 2 (Cody-Waite split of ln2), exp(r) by its Taylor
    polynomial to degree 13, 2**k (k >= -58) as an exact product of powers of two.
    """
    k = np.floor(d * _INV_LN2 + 0.5)
    r = (d - k * _LN2_HI) - k * _LN2_LO
    p = 1.6059043836821613e-10
    p = p * r + 2.08767569878681e-09
    p = p * r + 2.505210838544172e-08
    p = p * r + 2.755731922398589e-07
    p = p * r + 2.7557319223985893e-06
    p = p * r + 2.48015873015873e-05
    p = p * r + 0.0001984126984126984
    p = p * r + 0.001388888888888889
    p = p * r + 0.008333333333333333
    p = p * r + 0.041666666666666664
    p = p * r + 0.16666666666666666
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    t = -k
    f = 1.0
    f = f * (2.3283064365386963e-10 if t >= 32.0 else 1.0)
    t = t - (32.0 if t >= 32.0 else 0.0)
    f = f * (1.52587890625e-05 if t >= 16.0 else 1.0)
    t = t - (16.0 if t >= 16.0 else 0.0)
    f = f * (0.00390625 if t >= 8.0 else 1.0)
    t = t - (8.0 if t >= 8.0 else 0.0)
    f = f * (0.0625 if t >= 4.0 else 1.0)
    t = t - (4.0 if t >= 4.0 else 0.0)
    f = f * (0.25 if t >= 2.0 else 1.0)
    t = t - (2.0 if t >= 2.0 else 0.0)
    f = f * (0.5 if t >= 1.0 else 1.0)
    return p * f


@njit(cache=True, inline="always", error_model="numpy")
def log_small(a):
    """ln(a) for 1 <= a < 12, branch-free (vectorisable); ln(1) = 0 exactly.

    a = 2**e m with m in [0.75, 1.5); ln m = 2 atanh(s), s = (m-1)/(m+1), |s| <= 0.2,
    by its odd series to s**25.
    """
    e = 0.0
    m = a
    big = m >= 6.0
    m = m * (0.125 if big else 1.0)
    e = e + (3.0 if big else 0.0)
    big = m >= 3.0
    m = m * (0.25 if big else 1.0)
    e = e + (2.0 if big else 0.0)
    big = m >= 1.5
    m = m * (0.5 if big else 1.0)
    e = e + (1.0 if big else 0.0)
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    p = 1.0 / 25.0
    p = p * z + 1.0 / 23.0
    p = p * z + 1.0 / 21.0
    p = p * z + 1.0 / 19.0
    p = p * z + 1.0 / 17.0
    p = p * z + 1.0 / 15.0
    p = p * z + 1.0 / 13.0
    p = p * z + 1.0 / 11.0
    p = p * z + 1.0 / 9.0
    p = p * z + 1.0 / 7.0
    p = p * z + 1.0 / 5.0
    p = p * z + 1.0 / 3.0
    return e * _LN2_HI + (2.0 * s + (2.0 * s * z * p + e * _LN2_LO))


@njit(cache=True, error_model="numpy", fastmath=_CONTRACT)
def apply_exp_neg(x, out):
    """out[i] = exp_neg(x[i]) (for tests)."""
    for i in range(x.size):
        out[i] = exp_neg(x[i])


@njit(cache=True, error_model="numpy", fastmath=_CONTRACT)
def apply_log_small(x, out):
    """out[i] = log_small(x[i]) (for tests)."""
    for i in range(x.size):
        out[i] = log_small(x[i])


@njit(cache=True)
def first_out_of_range(cells, n, values, k, sensor, s):
    """Index of the first observation with an index outside its range, or -1.

    A branch-free (vectorised) pass over blocks; only a block with a bad entry is
    searched element by element.
    """
    size = cells.size
    for b0 in range(0, size, 4096):
        b1 = min(size, b0 + 4096)
        bad = 0
        for m in range(b0, b1):
            c = cells[m]
            y = values[m]
            q = sensor[m]
            bad |= (c < 0) | (c >= n) | (y < 0) | (y >= k) | (q < 0) | (q >= s)
        if bad:
            for m in range(b0, b1):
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


@njit(cache=True, error_model="numpy", fastmath=_CONTRACT)
def _renormalise_generic(logp, touched, lo, hi, d, mx, acc):
    """Subtract the logsumexp of rows touched[lo:hi] in place; return #rows all -inf.

    Scratch: d (K, _BLOCK), mx (_BLOCK,), acc (_BLOCK,). Rows with every entry -inf
    (no state left) become NaN.
    """
    k = logp.shape[1]
    n_bad = 0
    for b0 in range(lo, hi, _BLOCK):
        w = min(hi, b0 + _BLOCK) - b0
        for q in range(w):  # gather + row maximum
            c = touched[b0 + q]
            m = logp[c, 0]
            for j in range(1, k):
                v = logp[c, j]
                m = v if v > m else m
            mx[q] = m
        for j in range(k):
            for q in range(w):
                c = touched[b0 + q]
                d[j, q] = logp[c, j] - mx[q]
        for q in range(w):
            acc[q] = 0.0
        for j in range(k):  # vectorised: sum of exp over the row
            for q in range(w):
                x = d[j, q]
                keep = x > _NEGLIGIBLE  # False for NaN (all -inf row) and -inf
                e = exp_neg(x if keep else 0.0)
                acc[q] += e if keep else 0.0
        if k <= MAX_K_FAST_LOG:
            for q in range(w):
                a = acc[q]
                good = a >= 1.0  # the max term contributes exactly 1
                acc[q] = log_small(a if good else 1.0) if good else np.nan
        else:
            for q in range(w):
                acc[q] = np.log(acc[q]) if acc[q] >= 1.0 else np.nan
        for q in range(w):
            c = touched[b0 + q]
            la = acc[q]
            if la != la:  # NaN: the row had no finite entry
                n_bad += 1
                for j in range(k):
                    logp[c, j] = np.nan
            else:
                for j in range(k):
                    logp[c, j] = d[j, q] - la
    return n_bad


@njit(cache=True, error_model="numpy", fastmath=_CONTRACT)
def _renormalise_k3(logp, touched, lo, hi, d, mx, acc):
    """K = 3 case of :func:`_renormalise_generic`: exp of the two non-maximal entries only."""
    n_bad = 0
    for b0 in range(lo, hi, _BLOCK):
        w = min(hi, b0 + _BLOCK) - b0
        for q in range(w):
            c = touched[b0 + q]
            d[0, q] = logp[c, 0]
            d[1, q] = logp[c, 1]
            d[2, q] = logp[c, 2]
        for q in range(w):  # vectorised from here to the scatter
            x0 = d[0, q]
            x1 = d[1, q]
            x2 = d[2, q]
            m01 = x1 if x1 > x0 else x0
            m = x2 if x2 > m01 else m01
            arg = 2 if x2 > m01 else (1 if x1 > x0 else 0)
            y0 = x0 - m
            y1 = x1 - m
            y2 = x2 - m
            d[0, q] = y0
            d[1, q] = y1
            d[2, q] = y2
            o1 = y0 if arg != 0 else y1  # the two entries other than the maximum
            o2 = y2 if arg != 2 else y1
            k1 = o1 > _NEGLIGIBLE  # False for NaN (all -inf row) and -inf
            k2 = o2 > _NEGLIGIBLE
            e1 = exp_neg(o1 if k1 else 0.0)
            e2 = exp_neg(o2 if k2 else 0.0)
            a = 1.0 + (e1 if k1 else 0.0) + (e2 if k2 else 0.0)
            good = m > -np.inf  # False for an all -inf row
            mx[q] = log_small(a) if good else np.nan
        for q in range(w):
            la = mx[q]
            d[0, q] = d[0, q] - la
            d[1, q] = d[1, q] - la
            d[2, q] = d[2, q] - la
        for q in range(w):
            c = touched[b0 + q]
            logp[c, 0] = d[0, q]
            logp[c, 1] = d[1, q]
            logp[c, 2] = d[2, q]
            n_bad += mx[q] != mx[q]
    return n_bad


@njit(cache=True, error_model="numpy", fastmath=_CONTRACT)
def _renormalise_k2(logp, touched, lo, hi, d, mx, acc):
    """K = 2 case of :func:`_renormalise_generic`: one exp per row."""
    n_bad = 0
    for b0 in range(lo, hi, _BLOCK):
        w = min(hi, b0 + _BLOCK) - b0
        for q in range(w):
            c = touched[b0 + q]
            d[0, q] = logp[c, 0]
            d[1, q] = logp[c, 1]
        for q in range(w):
            x0 = d[0, q]
            x1 = d[1, q]
            m = x1 if x1 > x0 else x0
            y0 = x0 - m
            y1 = x1 - m
            d[0, q] = y0
            d[1, q] = y1
            o = y0 if x1 > x0 else y1
            k1 = o > _NEGLIGIBLE
            e = exp_neg(o if k1 else 0.0)
            a = 1.0 + (e if k1 else 0.0)
            good = m > -np.inf
            mx[q] = log_small(a) if good else np.nan
        for q in range(w):
            c = touched[b0 + q]
            la = mx[q]
            logp[c, 0] = d[0, q] - la
            logp[c, 1] = d[1, q] - la
            n_bad += la != la
    return n_bad


@njit(cache=True)
def _renormalise(logp, touched, lo, hi, d, mx, acc):
    """Subtract the logsumexp of rows touched[lo:hi] in place; return #rows all -inf.

    Scratch: d (K, _BLOCK), mx (_BLOCK,), acc (_BLOCK,). Rows with every entry -inf
    (no state left) become NaN; a state at -inf stays at -inf.
    """
    k = logp.shape[1]
    if k == 3:
        return _renormalise_k3(logp, touched, lo, hi, d, mx, acc)
    if k == 2:
        return _renormalise_k2(logp, touched, lo, hi, d, mx, acc)
    return _renormalise_generic(logp, touched, lo, hi, d, mx, acc)


@njit(cache=True, inline="always")
def _add_row(logp, c, ll, s, y):
    """logp[c, :] += ll[s, :, y] (unrolled for K = 2, 3)."""
    k = logp.shape[1]
    if k == 3:
        logp[c, 0] += ll[s, 0, y]
        logp[c, 1] += ll[s, 1, y]
        logp[c, 2] += ll[s, 2, y]
    elif k == 2:
        logp[c, 0] += ll[s, 0, y]
        logp[c, 1] += ll[s, 1, y]
    else:
        for j in range(k):
            logp[c, j] += ll[s, j, y]


@njit(cache=True, error_model="numpy")
def _serial(logp, cells, values, ll, sensor):
    k = logp.shape[1]
    for m in range(cells.size):
        _add_row(logp, cells[m], ll, sensor[m], values[m])
    touched = np.unique(cells).astype(np.int64)
    d = np.empty((k, _BLOCK))
    mx = np.empty(_BLOCK)
    acc = np.empty(_BLOCK)
    n_bad = _renormalise(logp, touched, 0, touched.size, d, mx, acc)
    return touched, n_bad


@njit(cache=True, parallel=True, error_model="numpy")
def _parallel(logp, cells, values, ll, sensor, n_parts):
    """Range-partitioned scatter + renormalise; returns (touched, n_impossible)."""
    n, k = logp.shape
    n_obs = cells.size
    mark = np.zeros(n, dtype=np.uint8)
    counts = np.zeros(n_parts, dtype=np.int64)
    for t in prange(n_parts):
        lo = t * n // n_parts
        hi = (t + 1) * n // n_parts
        cnt = 0
        for m in range(n_obs):
            c = cells[m]
            if c >= lo and c < hi:
                _add_row(logp, c, ll, sensor[m], values[m])
                cnt += 1 - mark[c]
                mark[c] = 1
        counts[t] = cnt
    offsets = np.zeros(n_parts + 1, dtype=np.int64)
    for t in range(n_parts):
        offsets[t + 1] = offsets[t] + counts[t]
    touched = np.empty(offsets[n_parts], dtype=np.int64)
    bad = np.zeros(n_parts, dtype=np.int64)
    for t in prange(n_parts):
        lo = t * n // n_parts
        hi = (t + 1) * n // n_parts
        i = offsets[t]
        for c in range(lo, hi):
            if mark[c]:
                touched[i] = c
                i += 1
        d = np.empty((k, _BLOCK))
        mx = np.empty(_BLOCK)
        acc = np.empty(_BLOCK)
        bad[t] = _renormalise(logp, touched, offsets[t], offsets[t + 1], d, mx, acc)
    return touched, bad.sum()


# Fewer observations than this run on one thread. The update is memory-bound and each
# thread of the range-partitioned scatter scans every observation, so a second thread
# only shares the renormalisation (about 1.4x at best on two cores), while on a busy
# machine the end-of-loop barrier waits for a descheduled worker: measured 5-40x
# slower with two threads than with one on this shared 2-core machine.
PARALLEL_MIN_OBS = 1 << 20


def single_threaded(kernel, *args):
    """Call a numba ``parallel=True`` kernel on the calling thread only."""
    with one_thread():
        return kernel(*args)


def fused_update(logp, cells, values, ll, sensor):
    """Apply validated observations in place; return (sorted unique touched cells, n_impossible)."""
    n = logp.shape[0]
    if cells.size < _SERIAL_RATIO * n or cells.size < _SORT_MAX:
        return _serial(logp, cells, values, ll, sensor)  # sort the few touched cells
    n_threads = numba.get_num_threads()
    if cells.size < PARALLEL_MIN_OBS or n_threads == 1:
        return single_threaded(_parallel, logp, cells, values, ll, sensor, 1)
    return _parallel(logp, cells, values, ll, sensor, n_threads)
