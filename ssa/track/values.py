"""Risks and gains of one more look, per track or per search cell (seed 5.2-5.3, 6.3.3,
6.5.4), vectorised over tracks / cells; :mod:`ssa.track.allocation` spends the looks.

- :func:`position_miss_probability` -- the expected uniform cost (UCA, (6.13)) of a
  planar position estimate, P(||e|| > epsilon) for e ~ N(0, P_pos), by a fixed
  Gauss-Legendre rule over tracks at once.
- :func:`track_look_value` -- r0 - r1 of the accept-or-measure rule (6.14)-(6.16) with
  that cost: the risk saved by measuring a track once more.
- :func:`ternary_look_value` -- the stop risk minus the one-look-ahead risk of a K-state
  search cell (5.2, 5.3 with L = 1; (6.3)-(6.8) for K = 2).
- :func:`categorical_renyi_gain` -- the expected Renyi gain of one look at a K-state
  cell ((6.23) for K states).

Conventions as in :mod:`ssa.core.decision`: ``likelihood[x, y] = P(Y = y | X = x)``;
``cost[d, x]`` = cost of deciding d when the state is x (docs/design.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erfc, xlogy

from orbits.constants import MU_EARTH, SIDEREAL_DAY
from orbits.elements import inverse_semi_major_axis
from ssa.core.checks import check_scalar

__all__ = ["categorical_renyi_gain", "miss_above", "miss_bounds", "orbit_horizon", "position_miss_probability",
           "post_covariance", "scaled_covariance", "ternary_look_value", "track_look_value"]

# Gauss-Legendre rule of position_miss_probability: GL_NODES nodes per panel; panel
# breakpoints where the erfc argument crosses ERFC_BREAKS and where the Gaussian
# argument crosses GAUSS_BREAKS (see the function's docstring).
GL_NODES = 8
ERFC_BREAKS = np.array([0.5, 1.0, 2.0, 3.0, 4.5, 6.5, 9.0])
GAUSS_BREAKS = np.array([1.0, 2.0, 4.0, 8.0])
_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_NODES)
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)


def _eig2(P):
    """Eigenvalues l1 >= l2 >= 0 of symmetric 2x2 matrices (T, 2, 2), closed form."""
    a, d = P[:, 0, 0], P[:, 1, 1]
    b = 0.5 * (P[:, 0, 1] + P[:, 1, 0])
    l1 = 0.5 * (a + d) + np.hypot(0.5 * (a - d), b)
    det = a * d - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        l2 = np.where(l1 > 0, det / np.where(l1 > 0, l1, 1.0), 0.0)  # no cancellation in l2
    return l1, np.clip(l2, 0.0, None), det


def position_miss_probability(P_pos, epsilon) -> np.ndarray:
    """P(||e|| > epsilon) for e ~ N(0, P_pos): the expected UCA cost (6.13) (T,).

    ``P_pos`` (T, 2, 2) position covariances [km^2] (symmetric positive semi-definite);
    ``epsilon`` [km] > 0. With the eigenvalues l1 >= l2 of P_pos, ||e||^2 = l1 z1^2 +
    l2 z2^2 (z standard normal); conditioning on z1 (the larger variance),

        P(||e|| > eps) = erfc(A / sqrt 2) + 2 int_0^A phi(z) erfc(sqrt((eps^2 - l1 z^2) / (2 l2))) dz

    with A = eps / sqrt(l1), B = eps / sqrt(2 l2). Substituting z = A cos(t) removes the
    square-root end point: the integral is
    (2 A / sqrt(2 pi)) int_0^{pi/2} exp(-A^2 cos^2 t / 2) erfc(B sin t) sin t dt, a smooth
    integrand evaluated without cancellation (small probabilities keep their relative
    accuracy). Fixed Gauss-Legendre: ``GL_NODES`` nodes on each panel between the
    per-track breakpoints where B sin t crosses ``ERFC_BREAKS`` and A cos t crosses
    ``GAUSS_BREAKS`` (beyond B sin t = 9, erfc < 5e-37). Vectorised over tracks, ~100
    evaluations each; within 1e-11 absolute of an adaptive quadrature over sigma ratios
    1 to 1e-7 (tests/track/test_values.py). l2 = 0 is exact (a 1-D erfc).
    """
    eps = check_scalar("epsilon", epsilon)
    if eps <= 0:
        raise ValueError(f"epsilon must be > 0; got {epsilon!r}")
    P = np.asarray(P_pos, dtype=np.float64)
    if P.ndim != 3 or P.shape[1:] != (2, 2):
        raise ValueError(f"P_pos must have shape (T, 2, 2); got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("P_pos must be finite")
    l1, l2, det = _eig2(P)
    tol = 1e-12 * np.maximum(l1, 0.0)
    if np.any((P[:, 0, 0] < -tol) | (P[:, 1, 1] < -tol) | (det < -1e-12 * l1 * l1)):
        raise ValueError("P_pos must be positive semi-definite")
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        A = eps / np.sqrt(l1)
        B = eps / np.sqrt(2.0 * l2)
        n = A.shape[0]
        br = np.concatenate(
            [
                np.zeros((n, 1)),
                np.arcsin(np.minimum(ERFC_BREAKS[None, :] / B[:, None], 1.0)),
                np.arccos(np.minimum(GAUSS_BREAKS[None, :] / A[:, None], 1.0)),
                np.full((n, 1), 0.5 * np.pi),
            ],
            axis=1,
        )
        br.sort(axis=1)
        lo, hi = br[:, :-1, None], br[:, 1:, None]
        t = lo + (hi - lo) * (0.5 * (_GL_X + 1.0))  # (T, panels, nodes)
        w = (hi - lo) * (0.5 * _GL_W)
        f = np.exp(-0.5 * (A[:, None, None] * np.cos(t)) ** 2) * erfc(B[:, None, None] * np.sin(t)) * np.sin(t)
        integral = np.einsum("tpn,tpn->t", f, w)
        out = erfc(A / _SQRT2) + (2.0 / _SQRT2PI) * A * np.where(l2 > 0, integral, 0.0)
    return np.clip(np.where(l1 > 0, out, 0.0), 0.0, 1.0)


def _position_block(name, P):
    P = np.asarray(P, dtype=np.float64)
    if P.ndim != 3 or P.shape[1] != P.shape[2] or P.shape[1] < 2:
        raise ValueError(f"{name} must have shape (T, n, n) with n >= 2; got {P.shape}")
    return P[:, :2, :2]


def track_look_value(P_pred, P_post, epsilon, c_e=(1.0, 1.0), kappa: float = 1.0, c_obs=0.0) -> np.ndarray:
    """r0 - r1 (T,): the risk saved by measuring each track once more (seed (6.14)-(6.16),
    uniform cost (6.13)).

    r0 = c_e[0] m(P_pred) -- accept the estimate without the look (tau = 0);
    r1 = c_e[1] m(P_post) + kappa c_obs -- measure (tau = 1);
    m(P) = :func:`position_miss_probability` of the position block P[:, :2, :2] (the
    state is [x, y, vx, vy], km and km/s). ``P_pred`` (T, n, n) is the covariance at the
    look time without the look, ``P_post`` (T, n, n) the covariance after it (the
    filter's covariance does not depend on the measured value); ``epsilon`` [km];
    ``c_obs`` scalar or (T,) (e.g. the Renyi observation cost (6.22)). Positive: the look
    is worth its cost (the seed's measure rule r1 < r0).
    """
    ce0 = check_scalar("c_e[0]", c_e[0])
    ce1 = check_scalar("c_e[1]", c_e[1])
    kap = check_scalar("kappa", kappa)
    c = np.asarray(c_obs, dtype=np.float64)
    if not np.all(np.isfinite(c)):
        raise ValueError("c_obs must be finite")
    pp = _position_block("P_pred", P_pred)
    pq = _position_block("P_post", P_post)
    if pp.shape != pq.shape:
        raise ValueError(f"P_pred and P_post must have the same shape; got {pp.shape}, {pq.shape}")
    return ce0 * position_miss_probability(pp, epsilon) - (ce1 * position_miss_probability(pq, epsilon) + kap * c)


def orbit_horizon(x, mu: float = MU_EARTH, cap: float = SIDEREAL_DAY) -> np.ndarray:
    """(T,) [s]: one orbital period of each planar state x (T, 4) [km, km/s], 2 pi sqrt(a^3 /
    mu) with 1 / a = 2 / r - v^2 / mu (vis-viva), capped at ``cap`` [s]; an open orbit (1 / a
    <= 0) gets ``cap``. The horizon at which a track look's value is also weighed: the
    object comes round again after one period, and its track should still know its cell."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 4)
    inv_a = inverse_semi_major_axis(x[:, :2], x[:, 2:], mu)
    closed = inv_a > 0.0
    period = np.full(len(x), float(cap))
    with np.errstate(divide="ignore"):
        period[closed] = np.minimum(2.0 * math.pi * np.sqrt(inv_a[closed] ** -3.0 / mu), cap)
    return period


def _likelihood(lik, k):
    L = np.asarray(lik, dtype=np.float64)
    if L.ndim != 2 or L.shape[0] != k or L.shape[1] < 1:
        raise ValueError(f"likelihood must have shape ({k}, Y) to match K = {k}; got {L.shape}")
    if not np.all(np.isfinite(L)) or np.any(L < 0) or np.any(np.abs(L.sum(axis=1) - 1.0) > 1e-9):
        raise ValueError("likelihood rows must be finite, >= 0 and sum to 1 within 1e-9")
    return L


def _probs(name, p):
    p = np.asarray(p, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"{name} must have shape (C, K) with K >= 2; got {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(np.abs(p.sum(axis=1) - 1.0) > 1e-9):
        raise ValueError(f"{name} rows must be finite, >= 0 and sum to 1 within 1e-9")
    return p


def categorical_renyi_gain(p, likelihood, alpha: float = 0.5, base: float = 2.0) -> np.ndarray:
    """Expected Renyi gain of one look at a K-state cell (C,), in bits for ``base`` 2
    ((6.23) for K states, seed 6.5.4).

    ``p`` (C, K) prior state probabilities; ``likelihood`` (K, Y), P(Y = y | X = x).
    E_y I_alpha(p(. | y) || p) with P(y) = sum_x p_x L[x, y], p(x | y) = p_x L[x, y] / P(y),
    I_alpha(q || p) = log(sum_x q_x^alpha p_x^(1 - alpha)) / (alpha - 1). Reduced form:
    sum_x p(x | y)^alpha p_x^(1-alpha) = S_y / P(y)^alpha with S_y = sum_x p_x L[x, y]^alpha,
    so the gain is sum_y P(y) (ln S_y - alpha ln P(y)) / ((alpha - 1) ln base); outcomes
    with P(y) = 0 contribute nothing. Equals ssa.core.information.bernoulli_renyi_gain
    for K = 2 and L = [[beta, 1 - beta], [1 - beta, beta]].
    """
    a = check_scalar("alpha", alpha)
    if a <= 0 or a == 1.0:
        raise ValueError(f"alpha must be > 0 and != 1; got {alpha!r}")
    lb = check_scalar("base", base)
    if lb <= 1:
        raise ValueError(f"base must be > 1; got {base!r}")
    p = _probs("p", p)
    L = _likelihood(likelihood, p.shape[1])
    with np.errstate(under="ignore"):
        py = p @ L  # (C, Y)
        s = p @ (L**a)
        out = (xlogy(py, s) - a * xlogy(py, py)).sum(axis=1) / ((a - 1.0) * math.log(lb))
    return np.maximum(out, 0.0)


def logsumexp_rows(a: np.ndarray) -> np.ndarray:
    """``scipy.special.logsumexp(a, axis=1, keepdims=True)`` of a real (C, K) array, the same
    float64 bits (scipy 1.17's steps: the row maximum taken out, its ties counted, the rest
    summed through log1p; where that is not finite, the plain log of the sum), without the
    array-API dispatch that costs most of a call on the few cells of one sensor's looks."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out_inf = np.log(np.sum(np.exp(a), axis=1, keepdims=True))
        a_max = np.max(a, axis=1, keepdims=True)
        at_max = a == a_max
        m = np.sum(at_max.astype(np.float64), axis=1, keepdims=True)
        rest = np.where(at_max, -np.inf, a)
        s = np.sum(np.exp(rest - a_max), axis=1, keepdims=True)
        s = np.where(s == 0, s, s / m)
        out = np.log1p(s) + np.log(m) + a_max
    return np.where(np.isfinite(out), out, out_inf)


def ternary_look_value(logp, likelihood, cost, c_obs) -> np.ndarray:
    """Stop risk minus one-look-ahead risk of a K-state search cell (C,) (seed 5.2, 5.3;
    (6.3)-(6.8) for K = 2): the risk one more look saves.

    ``logp`` (C, K) natural-log state probabilities (a belief map, ssa.core.belief;
    renormalised here); ``likelihood`` (K, Y), P(Y = y | X = x); ``cost`` (K, K),
    cost[d, x] of deciding d when the state is x (ssa.core.decision's convention;
    None = uniform 0-1); ``c_obs`` scalar or (C,) >= 0.

        r0 = min_d sum_x cost[d, x] p_x
        r1 = c_obs + sum_y min_d sum_x cost[d, x] p_x L[x, y]
           = c_obs + E_y[min_d risk of the posterior after y]

    Returns r0 - r1. Positive exactly when ssa.core.decision.sequential_decision with
    ``max_obs = 1`` says observe (r_min(1) < r_min(0)); K = 3 is the seed's ternary
    cell, any K >= 2 works.
    """
    lp = np.asarray(logp, dtype=np.float64)
    if lp.ndim != 2 or lp.shape[1] < 2:
        raise ValueError(f"logp must have shape (C, K) with K >= 2; got {lp.shape}")
    if np.any(np.isnan(lp)) or np.any(lp == np.inf):
        raise ValueError("logp must not hold NaN or +inf")
    k = lp.shape[1]
    L = _likelihood(likelihood, k)
    if cost is None:
        cst = np.ones((k, k)) - np.eye(k)
    else:
        cst = np.asarray(cost, dtype=np.float64)
        if cst.shape != (k, k) or not np.all(np.isfinite(cst)) or np.any(cst < 0):
            raise ValueError(f"cost must be a finite (K, K) = ({k}, {k}) matrix >= 0; got shape {cst.shape}")
    c = np.asarray(c_obs, dtype=np.float64)
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError("c_obs must be finite and >= 0")
    with np.errstate(under="ignore", invalid="ignore"):
        p = np.exp(lp - logsumexp_rows(lp))
    if not np.all(np.isfinite(p)):
        raise ValueError("logp rows must not be all -inf")
    with np.errstate(under="ignore"):
        r0 = (p @ cst.T).min(axis=1)
        # joint[c, x, y] = p_x L[x, y]; risk of decision d after y: sum_x cost[d, x] joint[c, x, y]
        risk_dy = np.einsum("dx,cx,xy->cdy", cst, p, L)
        r1 = risk_dy.min(axis=1).sum(axis=1) + c
    return r0 - r1


def miss_bounds(P: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (T,) on P(||e|| > eps), e ~ N(0, P[:, :2, :2]), from the
    largest eigenvalue l of the position block: erfc(eps / sqrt(2 l)) <= m <= exp(-eps^2 / (2 l))
    (one axis alone; both axes as wide as the widest). Where they settle a test, the exact
    quadrature of :func:`position_miss_probability` is not needed."""
    a, b, d = P[:, 0, 0], P[:, 0, 1], P[:, 1, 1]
    lam = np.maximum(0.5 * (a + d) + np.sqrt(0.25 * (a - d) ** 2 + b * b), 1e-300)
    return erfc(eps / np.sqrt(2.0 * lam)), np.exp(-eps * eps / (2.0 * lam))


def miss_above(P: np.ndarray, eps: float, level: float) -> np.ndarray:
    """(T,) bool: P(||e|| > eps) > level, exact where the bounds of :func:`miss_bounds` do not decide."""
    lo, hi = miss_bounds(P, eps)
    out = lo > level
    open_ = (lo <= level) & (hi > level)
    if open_.any():
        out[open_] = position_miss_probability(P[open_][:, :2, :2], eps) > level
    return out


def scaled_covariance(P: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """P / eps^2 (T, 4, 4): P(||e|| > eps) of e ~ N(0, P) is P(||e'|| > 1) of e' ~ N(0, P / eps^2)."""
    return P / (eps * eps)[:, None, None]


def post_covariance(P: np.ndarray, S: np.ndarray, Pxz: np.ndarray) -> np.ndarray:
    """P - Pxz S^-1 Pxz^T (T, 4, 4): the covariance after one more measurement (no data needed)."""
    K = np.linalg.solve(S, np.swapaxes(Pxz, 1, 2))  # (T, 2, 4) = S^-1 Pxz^T
    out = P - Pxz @ K
    return 0.5 * (out + np.swapaxes(out, 1, 2))
