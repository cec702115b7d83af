"""Fused Kepler-solve + state kernels for a population of planar orbits (numba).

One pass, parallel over chunks of orbits (or orbit x blocks of times) and
SIMD-vectorised: the Kepler solve of ``orbits.kepler.kepler_core`` and the
perifocal-to-inertial state are computed in registers, with no temporaries.

Layout choices that keep LLVM vectorising (checked with ``inspect_asm``):
- outputs are component-major buffers (2, N) or (2, N, T): interleaved (N, 2) stores
  defeat the vectoriser; callers hand out (N, 2) / (N, T, 2) views;
- the one-time loop is the ``prange`` loop itself: numba compiles a parfor body with
  ``noalias`` arguments, so LLVM needs no runtime alias checks. The same loop in a
  plain njit function, with this many input and output arrays, needs more checks
  than LLVM will emit and silently stays scalar (about 2x slower);
- the loop over times is a serial njit function called from the prange body with
  scalar elements and 1-D output rows (few alias checks); a loop nested directly in a
  prange body is not vectorised.

Rows of ``P``: M0 mean anomaly at t0 [rad], n mean motion [rad/s], a [km], e,
beta = sqrt(1 - e^2), vc = sqrt(mu/a) [km/s], cos omega, sin omega. Elements whose
Kepler check fails are flagged and redone by :func:`fix_states` with the safeguarded
solver.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._fastmath import reduce_angle
from ._parallel import run_kernel
from .kepler import _PI, kepler_core, kepler_safeguarded

_JIT_INLINE = dict(inline="always", error_model="numpy", fastmath=False)
_JIT_KERNEL = dict(parallel=True, error_model="numpy", fastmath=False, cache=True)
_JIT_SERIAL = dict(error_model="numpy", fastmath=False, cache=True)

BLOCK = 256
"""Times per work item in :func:`propagate_times` (orbit x block of times)."""


def pack(M0, n, a, e, beta, vc, cw, sw) -> np.ndarray:
    """The (8, N) C-contiguous parameter array the kernels take."""
    return np.ascontiguousarray(np.stack([M0, n, a, e, beta, vc, cw, sw]), dtype=np.float64)


@numba.njit(**_JIT_INLINE)
def _state_from_sc(a, e, beta, vc, cw, sw, s, c):
    """Inertial (x, y, vx, vy) from sin E, cos E; perifocal frame rotated by omega."""
    xp = a * (c - e)
    yp = a * beta * s
    k = vc / (1.0 - e * c)
    vxp = -k * s
    vyp = k * beta * c
    return cw * xp - sw * yp, sw * xp + cw * yp, cw * vxp - sw * vyp, sw * vxp + cw * vyp


@numba.njit(**_JIT_INLINE)
def _state_at(M, a, e, beta, vc, cw, sw, check_tol):
    mr, _ = reduce_angle(M)
    am = min(abs(mr), _PI)
    _, s, c, ok = kepler_core(am, e, check_tol)
    s = -s if mr < 0.0 else s
    x, y, vx, vy = _state_from_sc(a, e, beta, vc, cw, sw, s, c)
    return x, y, vx, vy, ok


@numba.njit(**_JIT_KERNEL)
def propagate_one(P, dt, r, v, bad, check_tol):
    """All N orbits to one time offset dt = t - t0 [s]; r, v: (2, N); bad: (N,) bool."""
    for i in numba.prange(P.shape[1]):
        x, y, vx, vy, ok = _state_at(P[0, i] + P[1, i] * dt, P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], check_tol)
        r[0, i] = x
        r[1, i] = y
        v[0, i] = vx
        v[1, i] = vy
        bad[i] = not ok


@numba.njit(**_JIT_SERIAL)
def _orbit_block(M0, n, a, e, beta, vc, cw, sw, dt, j0, j1, rx, ry, vx, vy, bad, check_tol):
    """One orbit (scalar elements), times j0..j1-1, into 1-D rows rx, ry, vx, vy, bad."""
    for j in range(j0, j1):
        x, y, u, w, ok = _state_at(M0 + n * dt[j], a, e, beta, vc, cw, sw, check_tol)
        rx[j] = x
        ry[j] = y
        vx[j] = u
        vy[j] = w
        bad[j] = not ok


@numba.njit(**_JIT_KERNEL)
def propagate_times(P, dt, r, v, bad, check_tol):
    """All N orbits to T time offsets dt (T,) [s]; r, v: (2, N, T); bad: (N, T) bool.

    Work items are (orbit, block of ``BLOCK`` times), so both N >> T and T >> N use
    every core.
    """
    N = P.shape[1]
    T = dt.shape[0]
    nblk = (T + BLOCK - 1) // BLOCK
    for item in numba.prange(N * nblk):
        i = item // nblk
        j0 = (item - i * nblk) * BLOCK
        _orbit_block(
            P[0, i], P[1, i], P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], dt, j0, min(T, j0 + BLOCK),
            r[0, i], r[1, i], v[0, i], v[1, i], bad[i], check_tol,
        )


@numba.njit(**_JIT_SERIAL)
def fix_states(P, dt, r, v, ii, jj):
    """Redo flagged (orbit ii[k], time jj[k]) entries with the safeguarded solver.

    r, v are (2, N, T) buffers and dt (T,); for the one-time case pass (2, N, 1)
    views, dt of shape (1,) and jj = 0. Rare, so serial.
    """
    for k in range(ii.shape[0]):
        i = ii[k]
        j = jj[k]
        mr, _ = reduce_angle(P[0, i] + P[1, i] * dt[j])
        E = kepler_safeguarded(min(abs(mr), _PI), P[3, i])
        s = math.sin(E)
        c = math.cos(E)
        s = -s if mr < 0.0 else s
        x, y, vx, vy = _state_from_sc(P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], s, c)
        r[0, i, j] = x
        r[1, i, j] = y
        v[0, i, j] = vx
        v[1, i, j] = vy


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
            raise ValueError(
                f"out must be an (r, v) pair returned by an earlier propagate call of shape {want}; "
                f"got {type(out).__name__} of shapes {[np.shape(x) for x in out] if isinstance(out, tuple | list) else '?'}"
            )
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
