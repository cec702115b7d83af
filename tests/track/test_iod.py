"""ssa.track.iod.initial_state: the truth inside the stated covariance over random orbits,
shapes, angles-only rows with a range guess, and validation."""

import numpy as np
import pytest
from scipy.stats import chi2

from orbits.constants import MU_EARTH, R_EARTH
from orbits.ground import GroundSites
from orbits.population import OrbitPopulation
from ssa.track.consistency import average_interval, nees
from ssa.track.iod import initial_state
from ssa.track.measurement import OPTICAL, RADAR, range_bearing, sample_measurements

N = 4000


def _random_truth(rng, n=N):
    """LEO to GEO, e in [0, 0.1), random orientation and anomaly; sites at random longitudes."""
    e = rng.uniform(0.0, 0.1, n)
    a = rng.uniform(R_EARTH + 400.0, 43_000.0, n) / (1.0 - e)
    pop = OrbitPopulation(a, e, rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n))
    r, v = pop.propagate(0.0)
    sites = GroundSites(rng.uniform(0, 2 * np.pi, n)).propagate(0.0)[0]
    return np.concatenate([r, v], axis=1), sites


def test_shapes_and_a_circular_orbit_seen_from_the_centre():
    z = np.array([[7000.0, 0.5], [42_000.0, -2.0]])
    x0, P0 = initial_state(z, np.zeros(2), 0.05, 5e-4)
    assert x0.shape == (2, 4) and P0.shape == (2, 4, 4)
    np.testing.assert_allclose(x0[0], [7000 * np.cos(0.5), 7000 * np.sin(0.5),
                                       -np.sqrt(MU_EARTH / 7000) * np.sin(0.5), np.sqrt(MU_EARTH / 7000) * np.cos(0.5)])
    # radial sigma = range sigma, cross-range = range * bearing sigma, velocity 20 % of v_circ
    u = np.array([np.cos(0.5), np.sin(0.5)])
    w = np.array([-np.sin(0.5), np.cos(0.5)])
    assert u @ P0[0, :2, :2] @ u == pytest.approx(0.05**2)
    assert w @ P0[0, :2, :2] @ w == pytest.approx((7000 * 5e-4) ** 2)
    np.testing.assert_allclose(np.diag(P0[0])[2:], (0.2 * np.sqrt(MU_EARTH / 7000)) ** 2)
    assert np.all(np.linalg.eigvalsh(P0) > 0)


def test_truth_lies_inside_the_covariance_over_random_orbits():
    """Range-bearing (RADAR noise) from random ground sites, 4000 random orbits.

    The position block's Mahalanobis d2 is chi2(2) (linearised measurement noise): its
    mean lies in the 99.9 % interval of an average of 4000 chi2(2) values. The full d2
    adds the circular-velocity guess's error, |dv| <~ e v_circ (< 0.1), against a sigma
    of 0.2 v_circ: the covariance is conservative there, so the mean stays below 4
    (chi2(4)) and at most 1.5 % of the orbits lie outside the chi2(4) 99 % region."""
    rng = np.random.default_rng(np.random.SeedSequence(11))
    truth, sites = _random_truth(rng)
    z = sample_measurements(truth[:, :2], sites, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, rng)
    x0, P0 = initial_state(z, sites, RADAR.sigma_range_km, RADAR.sigma_bearing_rad)
    d2_pos = nees(x0[:, :2], P0[:, :2, :2], truth[:, :2])
    lo, hi = average_interval(2, N, 0.999)
    assert lo <= d2_pos.mean() <= hi
    d2 = nees(x0, P0, truth)
    assert d2.mean() < 4.0
    assert np.mean(d2 > chi2.ppf(0.99, 4)) <= 0.015


def test_angles_only_with_a_range_guess():
    """OPTICAL angles from the sites, range guessed with a stated sigma (the guess drawn
    around the true range with that sigma): the position d2 is again chi2(2)."""
    rng = np.random.default_rng(np.random.SeedSequence(12))
    truth, sites = _random_truth(rng)
    z = sample_measurements(truth[:, :2], sites, OPTICAL.sigma_range_km, OPTICAL.sigma_bearing_rad, rng)
    assert np.isnan(z[:, 0]).all()
    true_range = range_bearing(truth, sites)[:, 0]
    rs = 0.05 * true_range
    guess = true_range + rs * rng.standard_normal(N)
    x0, P0 = initial_state(z, sites, np.inf, OPTICAL.sigma_bearing_rad, range_guess=guess, range_sigma_guess=rs)
    d2_pos = nees(x0[:, :2], P0[:, :2, :2], truth[:, :2])
    lo, hi = average_interval(2, N, 0.999)
    assert lo <= d2_pos.mean() <= hi
    assert np.all(np.linalg.eigvalsh(P0) > 0)


def test_mixed_rows_use_the_guess_only_where_angles_only():
    z = np.array([[1000.0, 0.3], [np.nan, 0.3]])
    s = np.array([[R_EARTH, 0.0], [R_EARTH, 0.0]])
    x0, _ = initial_state(z, s, np.array([0.05, np.inf]), 5e-4, range_guess=np.array([np.nan, 1000.0]),
                          range_sigma_guess=np.array([np.nan, 50.0]))
    np.testing.assert_allclose(x0[0], x0[1])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(sigma_range=np.inf), "range_guess"),
        (dict(sigma_range=np.inf, range_guess=-1.0, range_sigma_guess=1.0), "range_guess"),
        (dict(sigma_bearing=0.0), "sigma_bearing"),
        (dict(velocity_sigma_frac=0.0), "velocity_sigma_frac"),
        (dict(sigma_range=np.array([1.0, 2.0, 3.0])), "sigma_range"),
    ],
)
def test_rejects_bad_input(kwargs, match):
    args = dict(sigma_range=0.05, sigma_bearing=5e-4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        initial_state(np.array([[1000.0, 0.3]]), np.array([R_EARTH, 0.0]), **args)
