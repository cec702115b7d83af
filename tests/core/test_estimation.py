"""Sequential estimation risks (ssa.core.estimation, seed (6.13)-(6.17))."""

import math

import numpy as np
import pytest
from scipy import integrate
from scipy.special import erf
from scipy.stats import chi2

from ssa.core.estimation import (
    accept_or_measure,
    estimation_risks,
    expected_cost,
    one_look_covariance,
    uniform_miss_probability,
)


def test_one_dimensional_uniform_cost_is_the_normal_tail():
    P = np.array([1e-4, 0.01, 0.1, 1.0, 10.0]).reshape(-1, 1, 1)
    eps = 0.1
    got = uniform_miss_probability(P, eps)
    want = [1 - math.erf(eps / math.sqrt(2 * v)) for v in P.ravel()]
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


def test_printed_617_is_the_bound_halved():
    # (6.17) as printed: 1 - Erf(eps / (2 sqrt(2 P)))
    P, eps = 0.05, 0.1
    printed = 1 - erf(eps / (2 * math.sqrt(2 * P)))
    assert uniform_miss_probability(np.array([[[P]]]), eps / 2)[0] == pytest.approx(printed, abs=1e-14)


@pytest.mark.parametrize("n", [2, 3])
def test_exact_method_matches_chi_square_for_isotropic_covariance(n):
    lam, eps = 0.03, 0.2
    got = uniform_miss_probability(lam * np.eye(n)[None], eps)[0]
    assert got == pytest.approx(chi2.sf(eps**2 / lam, n), abs=1e-8)


def test_exact_method_matches_direct_integration_in_two_dimensions():
    cov = np.array([[0.02, 0.006], [0.006, 0.01]])
    eps = 0.15
    lam = np.linalg.eigvalsh(cov)
    # P(||e|| <= eps) in the eigenbasis, polar coordinates
    def dens(r, th):
        a, b = r * math.cos(th), r * math.sin(th)
        return r * math.exp(-0.5 * (a * a / lam[0] + b * b / lam[1])) / (2 * math.pi * math.sqrt(lam[0] * lam[1]))
    inside, _ = integrate.dblquad(dens, 0, 2 * math.pi, 0, eps, epsabs=1e-12, epsrel=1e-12)
    assert uniform_miss_probability(cov[None], eps)[0] == pytest.approx(1 - inside, abs=1e-8)


def test_monte_carlo_method_agrees_within_sampling_error():
    rng = np.random.default_rng(np.random.SeedSequence(7))
    cov = np.array([[[0.02, 0.006], [0.006, 0.01]], [[0.05, 0.0], [0.0, 0.001]]])
    z = rng.standard_normal((200_000, 2))
    mc = uniform_miss_probability(cov, 0.15, method="mc", samples=z)
    exact = uniform_miss_probability(cov, 0.15)
    se = np.sqrt(exact * (1 - exact) / z.shape[0])
    assert np.all(np.abs(mc - exact) < 4 * se)
    with pytest.raises(ValueError, match="samples"):
        uniform_miss_probability(cov, 0.15, method="mc")


def test_quadratic_cost_is_the_trace_616():
    cov = np.array([[[2.0, 0.3], [0.3, 1.0]]])
    assert expected_cost(cov, cost="quadratic")[0] == pytest.approx(3.0)
    nxt = one_look_covariance(cov, np.eye(2), 0.1 * np.eye(2), np.eye(2), np.eye(2))
    r = estimation_risks(cov, nxt, cost="quadratic", c_e=(1.0, 0.5), kappa=2.0, c_obs=0.1)
    assert r[0, 0] == pytest.approx(3.0)
    assert r[0, 1] == pytest.approx(0.5 * np.trace(nxt[0]) + 0.2)


def test_accept_or_measure_one_dimension():
    # F = 0.7, H = 1, Q = 0.01, R = 0.1 (seed 6.3.3.3): P_hat_{t+1} from P_hat_t
    P = np.array([[[0.8]], [[0.002]]])
    nxt = one_look_covariance(P, 0.7, 0.01, 1.0, 0.1)
    pb = 0.49 * P[:, 0, 0] + 0.01
    np.testing.assert_allclose(nxt[:, 0, 0], pb * 0.1 / (pb + 0.1), rtol=1e-14)
    r = estimation_risks(P, nxt, epsilon=0.1, c_obs=0.01)
    measure = accept_or_measure(r)
    # large uncertainty: measure; tiny uncertainty: accept
    assert measure.tolist() == [True, False]


def test_bad_arguments():
    with pytest.raises(ValueError, match="epsilon"):
        uniform_miss_probability(np.ones((1, 1, 1)), 0.0)
    with pytest.raises(ValueError, match="cost"):
        expected_cost(np.ones((1, 1, 1)), cost="cubic")
    with pytest.raises(ValueError, match="kappa"):
        estimation_risks(np.ones((1, 1, 1)), np.ones((1, 1, 1)), kappa=-1)


@pytest.mark.parametrize("small", [1e-8, 1e-12])
def test_uniform_miss_probability_elongated_covariance(small):
    """A nearly degenerate axis adds nothing: P(||e|| > eps) -> the 1-D erfc of the wide axis
    (the exact quadrature once lost the Gaussian's bulk on a range of sqrt(eps^2 / small))."""
    from scipy.special import erfc

    for wide, eps in ((1.0, 1.0), (4.0, 1.0), (1e-8, 1.0)):
        got = uniform_miss_probability(np.diag([small, wide])[None], eps)[0]
        assert got == pytest.approx(float(erfc(eps / np.sqrt(2 * wide))), abs=1e-6)
