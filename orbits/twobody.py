"""Two-body propagation of planar Cartesian states, any conic (universal variables).

``propagate_states(r, v, dt)`` moves P inertial states (r, v) by dt with the universal
Kepler equation and the Lagrange coefficients f, g, fdot, gdot (Vallado, "Fundamentals
of Astrodynamics and Applications", algorithm 8; Battin 1999, ch. 4.5): ellipses,
parabolas and hyperbolas alike, dt of either sign. The same unperturbed model as
``orbits.population`` (seed 5.4.2) but from a state instead of elements, for filters.

Units: km, s, km/s. Frame: planar Earth-centred inertial. Shapes: r, v (P, 2); dt scalar
or (P,); the result r1, v1 (P, 2).

Kernels (all numba code of this module is here; cache as in ``orbits._kernels``):
- ``fast_kernel``: branch-free, SIMD-friendly. A third-order Taylor guess of the
  universal anomaly chi in dt, three Newton steps on the universal Kepler equation with
  the Stumpff functions c2, c3 from their series (valid for |psi| = |alpha chi^2| <= 1,
  i.e. an eccentric-anomaly sweep of at most 1 rad on an ellipse), then f, g. A state
  is flagged when |psi| > 1, the last Newton step exceeds ``CHECK_TOL`` * |chi|, or the
  numbers are not finite; filter steps (dt of minutes) always take this path.
- ``robust_kernel`` (flagged states only): dt reduced modulo the period on an ellipse,
  closed-form Stumpff functions (half-angle forms, no cancellation), Newton's method kept
  inside a bracket of the root with bisection fallback. The universal Kepler function
  F(chi) is increasing (F' = r > 0), so the bracket search and the iteration cannot fail.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .parallel import run_kernel
from .constants import MU_EARTH

__all__ = ["CHECK_TOL", "propagate_components", "propagate_states", "stumpff"]

CHECK_TOL = 1e-9
"""Relative size of the fast path's last Newton step above which a state is redone."""

_JIT_INLINE = dict(inline="always", error_model="numpy", fastmath=False)
_JIT_KERNEL = dict(parallel=True, error_model="numpy", fastmath=False, cache=True)

# Stumpff series c2 = sum_k (-psi)^k / (2k+2)!, c3 = sum_k (-psi)^k / (2k+3)!, |psi| <= 1:
# the first neglected terms (k = 9) are 1/20! and 1/21! (< 5e-19 relative).
_C2 = tuple(1.0 / math.factorial(2 * k + 2) for k in range(9))
_C3 = tuple(1.0 / math.factorial(2 * k + 3) for k in range(9))


@numba.njit(**_JIT_INLINE)
def stumpff_series(psi):
    """(c2(psi), c3(psi)) from their series; accurate to 1 ulp-ish for |psi| <= 1."""
    z = -psi
    c2 = _C2[8]
    c3 = _C3[8]
    for k in range(7, -1, -1):
        c2 = _C2[k] + z * c2
        c3 = _C3[k] + z * c3
    return c2, c3


@numba.njit(**_JIT_INLINE)
def stumpff_closed(psi):
    """(c2, c3) for any psi: series for |psi| <= 1, half-angle closed forms otherwise."""
    if abs(psi) <= 1.0:
        return stumpff_series(psi)
    if psi > 0.0:
        y = math.sqrt(psi)
        s = math.sin(0.5 * y)
        return 2.0 * s * s / psi, (y - math.sin(y)) / (psi * y)
    y = math.sqrt(-psi)
    s = math.sinh(0.5 * y)
    return 2.0 * s * s / (-psi), (math.sinh(y) - y) / (-psi * y)


@numba.njit(**_JIT_INLINE)
def _lagrange(x, y, u, w, r0, sig0, alpha, sqmu, chi, c2, c3):
    """State at universal anomaly chi (with its c2, c3) from (x, y, u, w) at r0."""
    chi2 = chi * chi
    psi = alpha * chi2
    inv_r0 = 1.0 / r0
    f = 1.0 - chi2 * c2 * inv_r0
    # g = dt - chi^3 c3 / sqrt(mu), written with the converged chi (no cancellation with dt)
    g = (r0 * chi * (1.0 - psi * c3) + sig0 * chi2 * c2) / sqmu
    rx = f * x + g * u
    ry = f * y + g * w
    r = math.sqrt(rx * rx + ry * ry)
    inv_r = 1.0 / r
    fd = sqmu * chi * (psi * c3 - 1.0) * inv_r * inv_r0
    gd = 1.0 - chi2 * c2 * inv_r
    return rx, ry, fd * x + gd * u, fd * y + gd * w


@numba.njit(**_JIT_INLINE)
def _kepler_fun(chi, r0, sig0, alpha, c2, c3):
    """(sqrt(mu) t(chi), r(chi)): the universal Kepler function and its derivative."""
    chi2 = chi * chi
    psi = alpha * chi2
    F = sig0 * chi2 * c2 + (1.0 - alpha * r0) * chi2 * chi * c3 + r0 * chi
    dF = chi2 * c2 + sig0 * chi * (1.0 - psi * c3) + r0 * (1.0 - psi * c2)
    return F, dF


@numba.njit(**_JIT_KERNEL)
def fast_kernel(rv, dt, mu, out, bad):
    """Fast path for rv (4, P) rows x, y, vx, vy; dt (P,); out (4, P); bad (P,) bool."""
    sqmu = math.sqrt(mu)
    isqmu = 1.0 / sqmu
    imu = 1.0 / mu
    for i in numba.prange(rv.shape[1]):
        x = rv[0, i]
        y = rv[1, i]
        u = rv[2, i]
        w = rv[3, i]
        t = dt[i]
        r0 = math.sqrt(x * x + y * y)
        ir = 1.0 / r0
        rdot = (x * u + y * w) * ir
        sig0 = r0 * rdot * isqmu
        v2 = u * u + w * w
        alpha = 2.0 * ir - v2 * imu
        # chi(t) Taylor: dchi/dt = sqrt(mu)/r, so chi' = s/r0, chi'' = -s rdot/r0^2,
        # chi''' = s (2 rdot^2 / r0^3 - rddot / r0^2), rddot = (v^2 - rdot^2)/r0 - mu/r0^2
        rdd = ((v2 - rdot * rdot) - mu * ir) * ir
        chi = sqmu * t * ir * (1.0 + t * ir * (-0.5 * rdot + t * (2.0 * rdot * rdot * ir - rdd) * (1.0 / 6.0)))
        st = sqmu * t
        step = 0.0
        for _ in range(3):
            c2, c3 = stumpff_series(alpha * chi * chi)
            F, dF = _kepler_fun(chi, r0, sig0, alpha, c2, c3)
            step = (st - F) / dF
            chi = chi + step
        psi = alpha * chi * chi
        c2, c3 = stumpff_series(psi)
        ax, ay, bx, by = _lagrange(x, y, u, w, r0, sig0, alpha, sqmu, chi, c2, c3)
        ok = (abs(psi) <= 1.0) & (abs(step) <= CHECK_TOL * abs(chi) + 1e-300) & (abs(ax + ay + bx + by) < math.inf)
        # a flagged state keeps its input, so that out may be rv itself (in place)
        out[0, i] = ax if ok else x
        out[1, i] = ay if ok else y
        out[2, i] = bx if ok else u
        out[3, i] = by if ok else w
        bad[i] = not ok


@numba.njit(error_model="numpy", fastmath=False, cache=True)
def robust_one(x, y, u, w, t, mu):
    """(x, y, vx, vy) after dt = t by the bracketed Newton solver (any conic, any t)."""
    sqmu = math.sqrt(mu)
    r0 = math.sqrt(x * x + y * y)
    sig0 = (x * u + y * w) / sqmu
    alpha = 2.0 / r0 - (u * u + w * w) / mu
    if alpha > 0.0:  # ellipse: the state repeats every period
        period = 2.0 * math.pi / (sqmu * alpha * math.sqrt(alpha))
        t = t - period * math.floor(t / period + 0.5)
    st = sqmu * t
    if st == 0.0:
        return x, y, u, w
    # bracket [lo, hi] with F(lo) <= st <= F(hi); F(0) = 0 and F increases
    chi = st / r0
    lo, hi = 0.0, 0.0
    width = abs(chi)
    cand = chi
    for _ in range(2000):
        c2, c3 = stumpff_closed(alpha * cand * cand)
        F, _ = _kepler_fun(cand, r0, sig0, alpha, c2, c3)
        if (F >= st) == (st > 0.0):
            break
        if st > 0.0:
            lo = cand
        else:
            hi = cand
        cand = cand + (width if st > 0.0 else -width)
        width *= 2.0
    if st > 0.0:
        hi = cand
    else:
        lo = cand
    chi = 0.5 * (lo + hi)
    for _ in range(300):
        c2, c3 = stumpff_closed(alpha * chi * chi)
        F, dF = _kepler_fun(chi, r0, sig0, alpha, c2, c3)
        res = F - st
        if res == 0.0:
            break
        if res > 0.0:
            hi = chi
        else:
            lo = chi
        new = chi - res / dF
        if not (new > lo and new < hi):
            new = 0.5 * (lo + hi)
        done = abs(new - chi) <= 2.2e-16 * abs(new) or hi - lo <= 4.4e-16 * max(abs(hi), abs(lo))
        chi = new
        if done:
            break
    c2, c3 = stumpff_closed(alpha * chi * chi)
    return _lagrange(x, y, u, w, r0, sig0, alpha, sqmu, chi, c2, c3)


@numba.njit(**_JIT_KERNEL)
def robust_kernel(rv, dt, mu, out, idx):
    """Redo the states idx (K,) of rv (4, P) with :func:`robust_one` into out (4, P)."""
    for j in numba.prange(idx.shape[0]):
        i = idx[j]
        a, b, c, d = robust_one(rv[0, i], rv[1, i], rv[2, i], rv[3, i], dt[i], mu)
        out[0, i] = a
        out[1, i] = b
        out[2, i] = c
        out[3, i] = d


def stumpff(psi):
    """The Stumpff functions (c2(psi), c3(psi)) of an array psi (for tests and reference)."""
    psi = np.asarray(psi, dtype=np.float64)
    c2 = np.empty_like(psi)
    c3 = np.empty_like(psi)
    for k, p in enumerate(psi.flat):
        c2.flat[k], c3.flat[k] = _stumpff_scalar(float(p))
    return c2, c3


@numba.njit(cache=True)
def _stumpff_scalar(psi):
    return stumpff_closed(psi)


def propagate_components(rv: np.ndarray, dt: np.ndarray, mu: float = MU_EARTH, out=None) -> np.ndarray:
    """Unchecked core of :func:`propagate_states`: rv (4, P) C-contiguous rows x, y, vx, vy
    [km, km/s], dt (P,) [s] -> (4, P). For callers that already hold component-major
    arrays of valid states (the UKF's sigma points). ``out``: a (4, P) float64
    C-contiguous buffer to write into, which may be ``rv`` itself (in place)."""
    n = rv.shape[1]
    out = np.empty_like(rv) if out is None else out
    bad = np.empty(n, dtype=np.bool_)
    if n:
        run_kernel(fast_kernel, n, rv, dt, float(mu), out, bad)
        if bad.any():
            idx = np.flatnonzero(bad)
            run_kernel(robust_kernel, idx.size * 16, rv, dt, float(mu), out, idx)
    return out


def propagate_states(r, v, dt, mu=MU_EARTH):
    """States (r, v) [km, km/s] of shape (P, 2) moved by dt [s] (scalar or (P,)) -> (r1, v1).

    Planar two-body motion about a point mass mu [km^3/s^2], any conic; dt may be
    negative or zero. Raises ValueError for non-finite input, r = 0, mu <= 0 or
    mismatched shapes. The results are (P, 2) views of component-major buffers.
    """
    r = np.asarray(r, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 2 or r.shape != v.shape:
        raise ValueError(f"r and v must both have shape (P, 2); got {r.shape} and {v.shape}")
    n = r.shape[0]
    dt = np.asarray(dt, dtype=np.float64)
    if dt.ndim == 0:
        dt = np.full(n, float(dt))
    if dt.shape != (n,):
        raise ValueError(f"dt must be a scalar or have shape ({n},) [s]; got shape {dt.shape}")
    mu = float(mu)
    if not (math.isfinite(mu) and mu > 0.0):
        raise ValueError(f"mu = {mu!r} km^3/s^2: expected a positive finite gravitational parameter")
    for name, arr in (("r", r), ("v", v)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{name}[{i}] = {arr[i].tolist()}: expected a finite state vector (km, km/s)")
    if not np.isfinite(dt).all():
        i = int(np.flatnonzero(~np.isfinite(dt))[0])
        raise ValueError(f"dt[{i}] = {dt[i]!r}: expected a finite time step [s]")
    zero = (r[:, 0] == 0.0) & (r[:, 1] == 0.0)
    if zero.any():
        raise ValueError(f"r[{int(np.flatnonzero(zero)[0])}] = [0.0, 0.0]: expected a nonzero position [km]")
    rv = np.ascontiguousarray(np.concatenate([r.T, v.T]))
    out = propagate_components(rv, np.ascontiguousarray(dt), mu)
    return out[:2].T, out[2:].T
