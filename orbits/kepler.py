"""Kepler's equation ``E - e sin E = M`` for elliptic orbits (0 <= e < 1).

Two solvers, tested to agree to 1e-12 rad (``tests/test_orbits_kepler.py``):

``solve_kepler``
    numba kernel, parallel over elements and SIMD-vectorised. Markley's (1995) cubic
    starter (absolute error <= 4.4e-4 rad, relative <= 3e-4 for all e < 1, M in
    [0, pi]), then a Halley step and a Newton step on the residual evaluated without
    cancellation (``x - sin x`` by series when E < 0.25, so e -> 1, M -> 0 keeps full
    relative precision); sin/cos are evaluated once and rotated along. Both steps are
    checked: an element whose Halley step exceeds 2e-3 or whose Newton step exceeds
    ``1e-9 * E`` (never seen in the tests, but possible in principle, and always the
    case for NaN input) is re-solved by a safeguarded Newton-bisection iteration that
    cannot fail to converge. Nothing is left unchecked.
``solve_kepler_reference``
    plain numpy: Newton's method from a starter to the right of the root, where the
    residual is convex on [0, pi], so the iteration decreases monotonically onto the
    root (Danby); iterates until the step is below 4 ulp.

Both reduce M to [-pi, pi) internally, solve for |M| and use E(-M) = -E(M), then add
back the whole revolutions: the returned E satisfies |E - M| <= e and
E(M + 2 pi k) = E(M) + 2 pi k. Rows with e outside [0, 1) or non-finite input give NaN.
"""

from __future__ import annotations

import numpy as np

from ._kernels import CHECK_TOL, TWO_PI_HI, TWO_PI_LO, fix_kernel, solve_kernel
from ._kernels import SMALL_E as _SMALL_E
from .parallel import run_kernel
from ._units import strip

__all__ = ["solve_kepler", "solve_kepler_reference", "kepler_residual", "CHECK_TOL"]


def _as_flat_pair(M, e):
    M = strip(M, "rad", "M")
    e = strip(e, "", "e")
    try:
        Mb, eb = np.broadcast_arrays(M, e)
    except ValueError:
        raise ValueError(f"M (shape {M.shape}) and e (shape {e.shape}) do not broadcast") from None
    shape = Mb.shape
    return np.ascontiguousarray(Mb).reshape(-1), np.ascontiguousarray(eb).reshape(-1), shape


def _shaped(out, shape):
    out = out.reshape(shape)
    return out[()] if out.ndim == 0 else out


def solve_kepler(M, e, *, check_tol: float = CHECK_TOL):
    """Eccentric anomaly E [rad] solving E - e sin E = M, for 0 <= e < 1.

    M [rad] (float, array or astropy angle) and e broadcast together; the result has
    the broadcast shape (a numpy scalar for scalar input). Accuracy (tested against
    mpmath): |E - E_true| <= 1e-14 |E| + 1e-15 rad for every e < 1 and M, M -> 0
    included. E is in M's revolution (E - M in [-e, e]). Rows with e outside
    [0, 1) or non-finite values give NaN (no exception). ``check_tol`` is the size of
    the last (Newton) step, relative to E, above which a row is re-solved by the
    safeguarded iteration (exposed for testing; 0 or negative re-solves every row).
    """
    Mf, ef, shape = _as_flat_pair(M, e)
    out = np.empty(Mf.shape[0])
    bad = np.empty(Mf.shape[0], dtype=np.bool_)
    run_kernel(solve_kernel, Mf.shape[0], Mf, ef, out, bad, float(check_tol))
    if bad.any():
        fix_kernel(Mf, ef, out, np.flatnonzero(bad))
    return _shaped(out, shape)


def kepler_residual(E, e, M):
    """E - e sin E - M evaluated without cancellation near E = 0 (numpy, any shapes).

    Underflow of the series terms for tiny E is expected and not reported.
    """
    E, e, M = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (E, e, M)))
    with np.errstate(under="ignore"):
        s = np.sin(E)
        small = np.abs(E) < _SMALL_E
        z = E * E
        series = E * z * (
            1 / 6 - z * (1 / 120 - z * (1 / 5040 - z * (1 / 362880 - z * (1 / 39916800 - z / 6227020800))))
        )
        return np.where(small, series + (1.0 - e) * s, E - e * s) - M


def solve_kepler_reference(M, e, *, max_iter: int = 200):
    """Plain-numpy Kepler solver (reference for :func:`solve_kepler`; same contract).

    Newton from E0 = min(|M| + e, pi, (6|M|/0.95)**(1/3) when that is <= 1), a point
    where the residual is >= 0; the residual is increasing and convex on [0, pi], so
    the iterates decrease monotonically to the root. Only the unconverged elements are
    iterated. Stops when the step is below 4 ulp of E.
    """
    Mf, ef, shape = _as_flat_pair(M, e)
    with np.errstate(under="ignore"):  # tiny M, e: harmless underflow
        valid = np.isfinite(Mf) & (ef >= 0.0) & (ef < 1.0)
        Ms = np.where(valid, Mf, 0.0)
        es = np.where(valid, ef, 0.0)
        k = np.floor(Ms / (2.0 * np.pi) + 0.5)
        mr = (Ms - k * TWO_PI_HI) - k * TWO_PI_LO
        am = np.minimum(np.abs(mr), np.pi)
        E = np.minimum(am + es, np.pi)
        cubic = np.cbrt(am * (6.0 / 0.95))
        E = np.where((cubic <= 1.0) & (cubic < E), cubic, E)
        idx = np.flatnonzero(am > 0.0)
        E[am == 0.0] = 0.0
        for _ in range(max_iter):
            if idx.size == 0:
                break
            Ei, ei, ami = E[idx], es[idx], am[idx]
            f = kepler_residual(Ei, ei, ami)
            step = f / (1.0 - ei * np.cos(Ei))
            Ei = Ei - step
            E[idx] = Ei
            idx = idx[np.abs(step) > 8.9e-16 * Ei]
        E = np.where(mr < 0.0, -E, E)
        E = (E + k * TWO_PI_HI) + k * TWO_PI_LO
        return _shaped(np.where(valid, E, np.nan), shape)
