"""Bayesian sequential estimation: the accept-or-measure rule of seed 6.3.3 ((6.13)-(6.17)).

A Kalman filter (:mod:`ssa.core.kalman`) gives the estimate; the only decision is to
accept it (stop measuring, tau = 0) or to take one more measurement (tau = 1). Risks:

- tau = 0: r0 = c_e(0) E[C(x_hat, x)] under the posterior N(x_hat, P_hat_t) (6.14);
- tau = 1: r1 = c_e(1) E[C(x_hat_{t+1}, x_{t+1})] + kappa c_obs, with the covariance
  P_hat_{t+1} after one more predict + update, known now (the filter's covariance does
  not depend on the data) (6.15)-(6.16).

Costs ``cost``: ``"quadratic"``, C = ||e||^2, E[C] = trace(P) (6.16); ``"uniform"``
(UCA, (6.13)), C = 1 if ||e|| > epsilon else 0, E[C] = P(||e|| > epsilon) for
e ~ N(0, P):

- n = 1: erfc(epsilon / sqrt(2 P)). (6.17) as printed, 1 - Erf(epsilon / (2 sqrt(2 P))),
  is this with epsilon / 2 in place of epsilon, i.e. a bound of epsilon / 2 on |e|, which
  disagrees with (6.13); ssa-sim follows (6.13). Pass ``epsilon / 2`` to get (6.17)
  literally.
- n > 1: ||e||^2 = sum_i lambda_i z_i^2 with lambda the eigenvalues of P and z standard
  normal, a weighted chi-square. ``method="exact"`` (default): condition on one coordinate at a time,
  P(sum_i lambda_i z_i^2 <= q) = int phi(z) P(sum_{i<n} lambda_i z_i^2 <= q - lambda_n z^2) dz
  over |z| <= sqrt(q / lambda_n), down to erf for one coordinate: n - 1 nested scipy
  quadratures of smooth integrands per process (exact to ~1e-10; cost grows as
  ~50^(n-1) evaluations, fine for the small n of tracking states).
  ``method="mc"``: the fraction of ``samples`` (S, n) standard normal draws (given by
  the caller, common to every process so decisions change smoothly) with
  sum lambda_i z_i^2 > epsilon^2 (vectorised; standard error <= 0.5 / sqrt(S)).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate
from scipy.special import erfc

from ssa.core.checks import check_psd, check_scalar
from ssa.core.kalman import kf_covariance_step, kf_predict

__all__ = [
    "accept_or_measure",
    "estimation_risks",
    "expected_cost",
    "one_look_covariance",
    "uniform_miss_probability",
]


def _cov(cov) -> np.ndarray:
    c = np.asarray(cov, dtype=np.float64)
    if c.ndim < 2 or c.shape[-1] != c.shape[-2]:
        raise ValueError(f"cov must have shape (..., n, n); got {c.shape}")
    return c


def _chi2_mix_cdf(lam, q: float) -> float:
    """P(sum lam_i z_i^2 <= q) for lam > 0 (n,), by conditioning on the last coordinate:
    F_n(q) = int_{|z| <= sqrt(q / lam_n)} phi(z) F_{n-1}(q - lam_n z^2) dz,
    F_1(q) = erf(sqrt(q / (2 lam_1))), each level a scipy quad of a smooth integrand."""
    if q <= 0:
        return 0.0
    if len(lam) == 1:
        return math.erf(math.sqrt(q / (2.0 * lam[0])))
    head, last = lam[:-1], lam[-1]
    # beyond |z| = 38 the normal density is below 1e-300: capping the range keeps quad on
    # the Gaussian's bulk when lam_n is tiny (sqrt(q / lam_n) can be 1e4 or more)
    zmax = min(math.sqrt(q / last), 38.0)

    def f(z):
        return math.exp(-0.5 * z * z) * _chi2_mix_cdf(head, q - last * z * z)

    val, _ = integrate.quad(f, 0.0, zmax, epsabs=1e-13, epsrel=1e-12, limit=200)
    return min(1.0, 2.0 * val / math.sqrt(2.0 * math.pi))


def _exact_sf(lam: np.ndarray, q: float) -> float:
    lam = np.sort(lam[lam > 0])[::-1]  # largest weight innermost (the smoothest outer integrands)
    if lam.size == 0:
        return 0.0 if q >= 0 else 1.0
    return float(max(0.0, 1.0 - _chi2_mix_cdf(tuple(lam), q)))


def uniform_miss_probability(cov, epsilon: float, *, method: str = "exact", samples=None) -> np.ndarray:
    """P(||e|| > epsilon) for e ~ N(0, cov): the expected UCA cost (6.13) (...,).

    ``cov`` (..., n, n). n = 1 is the closed form erfc(epsilon / sqrt(2 P)); n > 1 uses
    ``method`` "exact" (nested quadrature per process) or "mc" with ``samples`` (S, n)
    standard normal draws from the caller's generator (see the module docstring).
    """
    eps = check_scalar("epsilon", epsilon)
    if eps <= 0:
        raise ValueError(f"epsilon must be > 0; got {epsilon!r}")
    c = _cov(cov)
    eig = check_psd("cov", c)
    n = c.shape[-1]
    if n == 1:
        var = c[..., 0, 0]
        with np.errstate(divide="ignore"):
            return np.where(var > 0, erfc(eps / np.sqrt(2.0 * np.where(var > 0, var, 1.0))), 0.0)
    lam = np.clip(eig, 0.0, None)  # (..., n)
    if method == "exact":
        flat = lam.reshape(-1, n)
        out = np.array([_exact_sf(row, eps * eps) for row in flat])
        return out.reshape(lam.shape[:-1])
    if method == "mc":
        if samples is None:
            raise ValueError("method='mc' needs samples: an (S, n) array of standard normal draws")
        z2 = np.asarray(samples, dtype=np.float64) ** 2
        if z2.ndim != 2 or z2.shape[1] != n:
            raise ValueError(f"samples must have shape (S, {n}); got {z2.shape}")
        r2 = np.einsum("...i,si->...s", lam, z2)
        return (r2 > eps * eps).mean(axis=-1)
    raise ValueError(f"method must be 'exact' or 'mc'; got {method!r}")


def expected_cost(cov, *, cost: str = "uniform", epsilon: float = 0.1, method: str = "exact", samples=None) -> np.ndarray:
    """E[C(x_hat, x)] under N(x_hat, cov) without the c_e factor (...,): trace (quadratic,
    (6.16)) or P(||e|| > epsilon) (uniform, (6.13), (6.17))."""
    if cost == "quadratic":
        return np.trace(_cov(cov), axis1=-2, axis2=-1)
    if cost == "uniform":
        return uniform_miss_probability(cov, epsilon, method=method, samples=samples)
    raise ValueError(f"cost must be 'uniform' or 'quadratic'; got {cost!r}")


def one_look_covariance(cov, F, Q, H, R) -> np.ndarray:
    """P_hat_{t+1}: the covariance after one more predict (6.9) and update (6.11) (P, n, n)."""
    c = _cov(cov)
    x = np.zeros(c.shape[:2])
    _, cov_bar = kf_predict(x, c, F, Q)
    return kf_covariance_step(cov_bar, H, R)


def estimation_risks(cov_now, cov_next, *, c_e=(1.0, 1.0), kappa: float = 1.0, c_obs=0.0, cost: str = "uniform",
                     epsilon: float = 0.1, method: str = "exact", samples=None) -> np.ndarray:
    """[r(tau = 0), r(tau = 1)] (..., 2) of accepting now vs one more measurement.

    r0 = c_e[0] E[C | cov_now] (6.14); r1 = c_e[1] E[C | cov_next] + kappa c_obs (6.16),
    (6.17). ``cov_now`` is P_hat_t, ``cov_next`` P_hat_{t+1}
    (:func:`one_look_covariance`); ``c_obs`` scalar or (...,) per process.
    """
    ce0 = check_scalar("c_e[0]", c_e[0])
    ce1 = check_scalar("c_e[1]", c_e[1])
    kappa = check_scalar("kappa", kappa)
    c_obs = np.asarray(c_obs, dtype=np.float64)
    if not np.all(np.isfinite(c_obs)):
        raise ValueError("c_obs must be finite")
    kw = dict(cost=cost, epsilon=epsilon, method=method, samples=samples)
    r0 = ce0 * expected_cost(cov_now, **kw)
    r1 = ce1 * expected_cost(cov_next, **kw) + kappa * c_obs
    r0, r1 = np.broadcast_arrays(r0, r1)
    return np.stack([r0, r1], axis=-1)


def accept_or_measure(risks) -> np.ndarray:
    """True where one more measurement is less risky: r(tau = 1) < r(tau = 0) (ties accept)."""
    r = np.asarray(risks)
    return r[..., 1] < r[..., 0]
