"""numba kernels behind :mod:`ssa.core.outcomes` (validated inputs only; no checks here).

One pass over the objects for the true state of the cells, one pass over each sensor's
map for its error counts: the per-step bookkeeping of every run, a few microseconds
where the equivalent numpy (sorts, masks, counts) costs tens per step.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def truth_of_cells_kernel(cells, ids, labels, truth, best_id, count):
    """truth[c] = label of the smallest-id object in cell c (cells[i] < 0: outside, skipped);
    ``truth`` (N,) zeros, ``count`` (N,) zeros and ``best_id`` (N,) scratch, filled in place.
    Returns the number of cells holding more than one object."""
    shared = 0
    for i in range(cells.size):
        c = cells[i]
        if c < 0:
            continue
        if count[c] == 0 or ids[i] < best_id[c]:
            best_id[c] = ids[i]
            truth[c] = labels[i]
        count[c] += 1
        if count[c] == 2:
            shared += 1
    return shared


@njit(cache=True)
def error_counts_kernel(decided, decision, truth, out):
    """out[:, s] = (missed, false, misclassified) of sensor row s: decided cells said empty
    that hold an object; said occupied that are empty; said occupied with the wrong class.
    decided (S, N) bool, decision (S, N) int, truth (N,) int, out (3, S) int64."""
    S, N = decided.shape
    for s in range(S):
        missed = false = miscls = 0
        for n in range(N):
            if decided[s, n]:
                d = decision[s, n]
                x = truth[n]
                if d == 0:
                    if x > 0:
                        missed += 1
                elif x <= 0:
                    false += 1
                elif d != x:
                    miscls += 1
        out[0, s] = missed
        out[1, s] = false
        out[2, s] = miscls
