"""Driver for the propagation kernels of ``orbits._kernels`` (packing, buffers, dispatch).

Rows of the packed parameter array ``P`` (8, N): M0 mean anomaly at t0 [rad], n mean
motion [rad/s], a [km], e, beta = sqrt(1 - e^2), vc = sqrt(mu/a) [km/s], cos omega,
sin omega. Elements whose Kepler check fails are flagged by the kernels and redone with
the safeguarded solver (``fix_states``).
"""

from __future__ import annotations

import numpy as np

from ._kernels import fix_states, propagate_one, propagate_times
from .parallel import run_kernel


def pack(M0, n, a, e, beta, vc, cw, sw) -> np.ndarray:
    """The (8, N) C-contiguous parameter array the kernels take."""
    return np.ascontiguousarray(np.stack([M0, n, a, e, beta, vc, cw, sw]), dtype=np.float64)


def _buffers(out, shape):
    """Component-major buffers of ``shape`` = (2, N[, T]): fresh, or behind ``out``."""
    if out is None:
        return np.empty(shape), np.empty(shape)
    try:
        r, v = out
        rb, vb = np.moveaxis(r, -1, 0), np.moveaxis(v, -1, 0)
    except (TypeError, ValueError):
        rb = vb = None
    for b in (rb, vb):
        if not (
            isinstance(b, np.ndarray)
            and b.shape == shape
            and b.dtype == np.float64
            and b.flags.c_contiguous
            and b.flags.writeable
        ):
            want = shape[1:] + (2,)
            got = [np.shape(x) for x in out] if isinstance(out, tuple | list) else type(out).__name__
            raise ValueError(f"out must be an (r, v) pair returned by an earlier propagate call of shape {want}; got {got}")
    if np.shares_memory(rb, vb):
        raise ValueError("out: r and v must not share memory")
    return rb, vb


def propagate(P, dt, check_tol, out=None):
    """Run the kernels on the (8, N) parameter array ``P`` (see :func:`pack`).

    dt: float or 1-D array of time offsets [s]. Returns r, v as (N, 2) for a float dt and
    (N, T, 2) for an array, as views of component-major buffers (not C-contiguous).
    ``out``: an (r, v) pair from an earlier call of the same shape, overwritten in place
    (saves the allocation and first-touch page faults of fresh buffers).
    """
    N = P.shape[1]
    if np.ndim(dt) == 0:
        dt = float(dt)
        r, v = _buffers(out, (2, N))
        bad = np.empty(N, dtype=np.bool_)
        run_kernel(propagate_one, N, P, dt, r, v, bad, check_tol)
        if bad.any():
            ii = np.flatnonzero(bad)
            fix_states(P, np.array([dt]), r[:, :, None], v[:, :, None], ii, np.zeros_like(ii))
        return r.T, v.T
    dt = np.ascontiguousarray(dt, dtype=np.float64)
    T = dt.shape[0]
    r, v = _buffers(out, (2, N, T))
    bad = np.empty((N, T), dtype=np.bool_)
    if N and T:
        run_kernel(propagate_times, N * T, P, dt, r, v, bad, check_tol)
        if bad.any():
            ii, jj = np.nonzero(bad)
            fix_states(P, dt, r, v, ii, jj)
    return np.moveaxis(r, 0, -1), np.moveaxis(v, 0, -1)
