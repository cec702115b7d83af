"""The UKF's consistency (Bar-Shalom, Li & Kirubarajan 2001, ch. 5.4) by Monte Carlo, and
the statistics of ssa.track.consistency."""

import numpy as np
import pytest
from scipy.stats import chi2

from orbits.constants import MU_EARTH, R_GEO
from orbits.ground import GroundSites
from orbits.twobody import propagate_states
from ssa.track.consistency import average_interval, nees, nis
from ssa.track.measurement import RADAR, sample_measurements
from ssa.track.ukf import UKFParams, process_noise, ukf_predict, ukf_update

N_RUNS = 100
N_STEPS = 60
DT = 60.0
PARAMS = UKFParams(q=1e-9)
P0 = np.diag([1.0, 1.0, 1e-6, 1e-6])  # 1 km, 1 m/s per axis
SITE = GroundSites(0.0)
OBJECTS = {"LEO": (7000.0, 0.3), "MEO": (26_560.0, 1.0), "GEO": (R_GEO, 0.2)}
SEEDS = dict(zip(OBJECTS, np.random.SeedSequence(20261216).spawn(len(OBJECTS))))


def _circular(radius, angle):
    v = np.sqrt(MU_EARTH / radius)
    return np.array([radius * np.cos(angle), radius * np.sin(angle), -v * np.sin(angle), v * np.cos(angle)])


@pytest.mark.parametrize("name", list(OBJECTS))
def test_nees_and_nis_averages_lie_in_the_chi_square_interval(name):
    """100 Monte Carlo runs of one object seen by ONE ground sensor (range-bearing, RADAR
    noise: 50 m, 0.5 mrad), a measurement every 60 s for 1 h, always (visibility is not
    checked: this tests the filter, not the geometry; the LEO is seen through the Earth
    for part of the hour).

    The 100 runs are 100 tracks in one filter call. Each run's truth starts from
    N(x0, P0) and the filter from x0 with P0 (1 km, 1 m/s per axis: small enough that the
    first steps are nearly linear; the range measurement is 20 times sharper). The truth
    moves by the same model the filter assumes: two-body motion plus a discrete
    white-noise-acceleration sample w ~ N(0, Q(60 s)) each step, q = 1e-9 km^2/s^3 (8.5 m
    and 0.24 m/s per step, the size of the measurement noise: the test exercises Q rather
    than relying on a q so small that it only hides model error). With the model exact,
    the NEES tests the filter's own approximations (the unscented transforms).

    Statistic: the NEES (n = 4) of the updated state and the NIS (n = 2) averaged over
    the 100 runs at each step, then over the 60 steps. Interval: the two-sided 95 %
    interval of the average of 100 independent chi2(n) values at ONE step,
    chi2.ppf([0.025, 0.975], 100 n) / 100 (Bar-Shalom 5.4.2; (3.46, 4.57) for the NEES,
    (1.63, 2.41) for the NIS). Averaging over steps too makes this interval
    conservative (the time average varies less), which is deliberate: the per-step values
    of one run are correlated, so the narrower interval of 6000 independent values would
    not hold. The seed is fixed (SeedSequence(20261216), one child per object), chosen
    before the first run."""
    rng = np.random.default_rng(SEEDS[name])
    radius, angle = OBJECTS[name]
    x0 = _circular(radius, angle)
    L0 = np.linalg.cholesky(P0)
    truth = x0 + rng.standard_normal((N_RUNS, 4)) @ L0.T
    x = np.tile(x0, (N_RUNS, 1))
    P = np.tile(P0, (N_RUNS, 1, 1))
    Lq = np.linalg.cholesky(process_noise(DT, PARAMS.q))
    nees_avg = np.empty(N_STEPS)
    nis_avg = np.empty(N_STEPS)
    for k in range(N_STEPS):
        t = (k + 1) * DT
        r, v = propagate_states(truth[:, :2], truth[:, 2:], DT)
        truth = np.concatenate([r, v], axis=1) + rng.standard_normal((N_RUNS, 4)) @ Lq.T
        site = np.repeat(SITE.propagate(t)[0], N_RUNS, axis=0)
        z = sample_measurements(truth[:, :2], site, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, rng)
        x, P = ukf_predict(x, P, DT, PARAMS)
        res = ukf_update(x, P, z, site, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, PARAMS)
        x, P = res.x, res.P
        nees_avg[k] = nees(x, P, truth).mean()
        nis_avg[k] = res.nis.mean()
        np.testing.assert_allclose(res.nis, nis(res.innovation, res.S), rtol=1e-10)
    lo, hi = average_interval(4, N_RUNS)
    assert lo <= nees_avg.mean() <= hi, f"time-averaged NEES {nees_avg.mean():.3f} outside [{lo:.3f}, {hi:.3f}]"
    lo, hi = average_interval(2, N_RUNS)
    assert lo <= nis_avg.mean() <= hi, f"time-averaged NIS {nis_avg.mean():.3f} outside [{lo:.3f}, {hi:.3f}]"


def test_average_interval_is_the_chi_square_quantile_of_the_sum():
    lo, hi = average_interval(4, 100)
    assert (lo, hi) == pytest.approx((chi2.ppf(0.025, 400) / 100, chi2.ppf(0.975, 400) / 100))
    assert (lo, hi) == pytest.approx((3.46, 4.57), abs=0.01)
    rng = np.random.default_rng(1)
    means = rng.chisquare(2, (20_000, 50)).mean(axis=1)
    lo, hi = average_interval(2, 50, 0.9)
    assert np.mean((means >= lo) & (means <= hi)) == pytest.approx(0.9, abs=0.01)
    with pytest.raises(ValueError, match="confidence"):
        average_interval(2, 10, 1.0)


def test_nees_and_nis_values():
    P = np.array([[[4.0, 0.0], [0.0, 1.0]]])
    assert nees(np.array([[2.0, 1.0]]), P, np.zeros((1, 2)))[0] == pytest.approx(2.0)
    S = np.array([[[4.0, 1.0], [1.0, 9.0]], [[4.0, 1.0], [1.0, 9.0]]])
    nu = np.array([[1.0, 3.0], [1.0, 3.0]])
    full = nu[0] @ np.linalg.solve(S[0], nu[0])
    np.testing.assert_allclose(nis(nu, S, np.array([False, True])), [full, 1.0])
    with pytest.raises(ValueError, match="shape"):
        nees(np.zeros((1, 2)), np.zeros((1, 3, 3)), np.zeros((1, 2)))


COAST_P0 = {"1 km": np.diag([1.0, 1.0, 1e-6, 1e-6]), "10 km": np.diag([100.0, 100.0, 1e-4, 1e-4])}
COAST_STEPS = (60, 240, 720)  # 1 h, 4 h, 12 h of 60 s steps


@pytest.mark.parametrize("p0", list(COAST_P0))
@pytest.mark.parametrize("name", list(OBJECTS))
def test_a_coast_predicted_in_one_transform_stays_realistic(name, p0):
    """The covariance of a track that coasts for hours (out of every sensor's view) must still
    describe its error: the tracker predicts a track from its last update in one unscented
    transform over the whole time since (ssa.sim.tracking), not step by step.

    200 Monte Carlo runs: truth from N(x0, P0), exact two-body motion (no process noise:
    the filter's q = 1e-15 only), 4 range-bearing measurements 60 s apart from one ground
    radar, then a coast. The mean NEES over the runs after 1, 4 and 12 h must lie within a
    factor 1.5 of chi-square(4)'s mean, 4: one Gaussian fitted to the transformed sigma
    points is not exact after hours of nonlinear motion (seen on these seeds: 3.2-4.9), but
    refitting one at every 60 s step, as the tracker did before, is not even that (seen: up
    to 46 after 4 h and 31-1,004 after 12 h: far more confident than its errors). Seeds
    fixed before the first run."""
    n, dt, params = 200, 60.0, UKFParams(q=1e-15)
    seed = np.random.SeedSequence([20261224, list(OBJECTS).index(name), list(COAST_P0).index(p0)])
    rng = np.random.default_rng(seed)
    radius, angle = OBJECTS[name]
    x0, P0 = _circular(radius, angle), COAST_P0[p0]
    truth = x0 + rng.standard_normal((n, 4)) @ np.linalg.cholesky(P0).T
    x, P = np.tile(x0, (n, 1)), np.tile(P0, (n, 1, 1))
    for k in range(1, 5):
        r, v = propagate_states(truth[:, :2], truth[:, 2:], dt)
        truth = np.concatenate([r, v], axis=1)
        site = np.repeat(SITE.propagate(k * dt)[0], n, axis=0)
        z = sample_measurements(truth[:, :2], site, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, rng)
        x, P = ukf_predict(x, P, dt, params)
        res = ukf_update(x, P, z, site, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, params)
        x, P = res.x, res.P
    for steps in COAST_STEPS:
        r, v = propagate_states(truth[:, :2], truth[:, 2:], steps * dt)
        x1, P1 = ukf_predict(x, P, steps * dt, params)
        mean = nees(x1, P1, np.concatenate([r, v], axis=1)).mean()
        assert 4.0 / 1.5 <= mean <= 4.0 * 1.5, f"{name}, P0 {p0}, after {steps * dt / 3600:g} h: mean NEES {mean:.2f}"
