"""ssa.track.ukf against filterpy's UnscentedKalmanFilter (same sigma points, dynamics,
measurements), the masked angles-only update against a plain 1-D update, and checks."""

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from orbits.constants import R_GEO
from orbits.ground import GroundSites
from orbits.twobody import propagate_states
from ssa.track.measurement import OPTICAL, RADAR, range_bearing, sample_measurements, wrap_angle
from ssa.track.ukf import (
    UKFParams, angle_between, atan_small, innovation, predict_measurement, process_noise, sigma_points, ukf_predict,
    ukf_update, weights,
)

PARAMS = UKFParams(alpha=1.0, beta=2.0, kappa=0.0, q=1e-10)
SITE = GroundSites(0.3)
DT = 60.0
N_STEPS = 25
ORBITS = {"LEO": 7000.0, "MEO": 26_560.0, "GEO": R_GEO}


def _circular(radius, angle):
    v = np.sqrt(398600.4418 / radius)
    return np.array([radius * np.cos(angle), radius * np.sin(angle), -v * np.sin(angle), v * np.cos(angle)])


def _fx(x, dt):
    r, v = propagate_states(x[None, :2], x[None, 2:], dt)
    return np.concatenate([r[0], v[0]])


def _circ_mean(angles, w):
    return np.arctan2(np.sin(angles) @ w, np.cos(angles) @ w)


def _filterpy(x0, P0, angles_only):
    pts = MerweScaledSigmaPoints(4, alpha=PARAMS.alpha, beta=PARAMS.beta, kappa=PARAMS.kappa)
    if angles_only:
        def hx(x, s):
            return np.array([np.arctan2(x[1] - s[1], x[0] - s[0])])

        def z_mean(sig, wm):
            return np.array([_circ_mean(sig[:, 0], wm)])

        def residual(a, b):
            return np.array([wrap_angle(a[0] - b[0])])

        f = UnscentedKalmanFilter(4, 1, DT, hx, _fx, pts, z_mean_fn=z_mean, residual_z=residual)
        f.R = np.array([[OPTICAL.sigma_bearing_rad**2]])
    else:
        def hx(x, s):
            return range_bearing(x, s)

        def z_mean(sig, wm):
            return np.array([sig[:, 0] @ wm, _circ_mean(sig[:, 1], wm)])

        def residual(a, b):
            d = np.asarray(a, dtype=float) - b
            d[1] = wrap_angle(d[1])
            return d

        f = UnscentedKalmanFilter(4, 2, DT, hx, _fx, pts, z_mean_fn=z_mean, residual_z=residual)
        f.R = np.diag([RADAR.sigma_range_km**2, RADAR.sigma_bearing_rad**2])
    f.x = x0.copy()
    f.P = P0.copy()
    f.Q = Q_continuous_white_noise(dim=2, dt=DT, spectral_density=PARAMS.q, block_size=2, order_by_dim=False)
    return f


def _assert_close(x, P, f, what):
    scale = np.sqrt(np.diag(f.P))
    np.testing.assert_allclose(x, f.x, rtol=1e-6, atol=1e-9, err_msg=what)
    assert np.all(np.abs(P - f.P) <= 1e-6 * np.outer(scale, scale)), what


def test_agrees_with_filterpy_leo_meo_geo_range_bearing_and_angles_only():
    """LEO, MEO, GEO seen from one ground site, range-bearing (RADAR noise) and angles-only
    (OPTICAL noise) copies of each, 6 tracks in one call, 25 predict / update steps of 60 s.
    filterpy's UnscentedKalmanFilter runs each track alone (angles-only ones with a 1-D
    measurement). x and P agree to 1e-6 relative (P relative to sqrt(P_ii P_jj)) at
    every step, and so do the NIS values."""
    rng = np.random.default_rng(np.random.SeedSequence(20261216))
    names = list(ORBITS)
    truth = np.array([_circular(ORBITS[n], 0.2 + 0.1 * i) for i, n in enumerate(names)] * 2)
    truth[:, 2:] *= 1.01  # slightly eccentric
    P0 = np.diag([1.0, 1.0, 1e-6, 1e-6])
    x = truth + rng.standard_normal(truth.shape) * np.sqrt(np.diag(P0))
    P = np.tile(P0, (6, 1, 1))
    ao = np.array([False] * 3 + [True] * 3)
    sr = np.where(ao, OPTICAL.sigma_range_km, RADAR.sigma_range_km)
    sb = np.where(ao, OPTICAL.sigma_bearing_rad, RADAR.sigma_bearing_rad)
    fps = [_filterpy(x[i], P0, ao[i]) for i in range(6)]
    for k in range(1, N_STEPS + 1):
        t = k * DT
        r, v = propagate_states(truth[:, :2], truth[:, 2:], DT)
        truth = np.concatenate([r, v], axis=1)
        site = np.repeat(SITE.propagate(t)[0], 6, axis=0)
        z = sample_measurements(truth[:, :2], site, sr, sb, rng)
        x, P = ukf_predict(x, P, DT, PARAMS)
        res = ukf_update(x, P, z, site, sr, sb, PARAMS)
        x, P = res.x, res.P
        for i, f in enumerate(fps):
            f.predict()
            f.update(z[i, 1:] if ao[i] else z[i], s=site[i])
            label = f"{names[i % 3]} {'angles-only' if ao[i] else 'range-bearing'} step {k}"
            _assert_close(x[i], P[i], f, label)
            assert res.nis[i] == pytest.approx(float(f.y @ f.SI @ f.y), rel=1e-6), label
        np.testing.assert_array_equal(res.dof, np.where(ao, 1, 2))


def _plain_bearing_update(x, P, s, zb, sb):
    """A plain 1-D UKF bearing update (numpy, one track)."""
    wm, wc = weights(PARAMS)
    X = sigma_points(x[None], P[None], PARAMS)[0]
    h = np.arctan2(X[:, 1] - s[1], X[:, 0] - s[0])
    zh = _circ_mean(h, wm)
    dz = wrap_angle(h - zh)
    S = wc @ (dz * dz) + sb**2
    Pxz = (wc * dz) @ (X - x)
    K = Pxz / S
    nu = wrap_angle(zb - zh)
    return x + K * nu, P - np.outer(K, K) * S, nu * nu / S


def test_masked_angles_only_update_equals_the_plain_1d_update():
    """The 2 x 2 algebra with the range row masked (S = diag(1, S_bb), range rows of the
    innovation and Pxz zero) is the 1-D update exactly (to rounding)."""
    rng = np.random.default_rng(3)
    T = 8
    x = np.array([_circular(r, a) for r, a in zip(rng.uniform(7000, 43_000, T), rng.uniform(-3, 3, T))])
    A = rng.standard_normal((T, 4, 4)) * np.array([1.0, 1.0, 1e-3, 1e-3])[:, None]
    P = A @ np.swapaxes(A, 1, 2) + np.diag([0.1, 0.1, 1e-8, 1e-8])
    s = rng.uniform(-6000, 6000, (T, 2))
    z = np.column_stack([np.full(T, np.nan), wrap_angle(range_bearing(x, s)[:, 1] + 1e-3 * rng.standard_normal(T))])
    res = ukf_update(x, P, z, s, np.inf, 2e-4, PARAMS)
    for i in range(T):
        xi, Pi, nisi = _plain_bearing_update(x[i], P[i], s[i], z[i, 1], 2e-4)
        np.testing.assert_allclose(res.x[i], xi, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(res.P[i], Pi, rtol=1e-9, atol=1e-12 * np.abs(Pi).max())
        assert res.nis[i] == pytest.approx(nisi, rel=1e-12)
    assert np.all(res.dof == 1) and np.all(res.innovation[:, 0] == 0.0)
    assert np.all(res.S[:, 0, 0] == 1.0) and np.all(res.S[:, 0, 1] == 0.0)


def test_sigma_points_and_weights_equal_filterpy():
    rng = np.random.default_rng(4)
    x = rng.standard_normal((3, 4)) * 1000
    A = rng.standard_normal((3, 4, 4))
    P = A @ np.swapaxes(A, 1, 2) + np.eye(4)
    for params in (PARAMS, UKFParams(alpha=0.5, beta=2.0, kappa=1.0)):
        pts = MerweScaledSigmaPoints(4, alpha=params.alpha, beta=params.beta, kappa=params.kappa)
        sig = sigma_points(x, P, params)
        for i in range(3):
            np.testing.assert_allclose(sig[i], pts.sigma_points(x[i], P[i]), rtol=1e-13, atol=1e-10)
        wm, wc = weights(params)
        np.testing.assert_allclose(wm, pts.Wm, rtol=1e-15)
        np.testing.assert_allclose(wc, pts.Wc, rtol=1e-15)


def test_process_noise_is_continuous_white_noise_acceleration():
    q = PARAMS.q
    np.testing.assert_allclose(
        process_noise(37.0, q), Q_continuous_white_noise(dim=2, dt=37.0, spectral_density=q, block_size=2,
                                                         order_by_dim=False), rtol=1e-15)
    assert process_noise(np.array([1.0, 2.0]), q).shape == (2, 4, 4)


def test_predict_dt_zero_without_noise_is_identity():
    x = np.array([_circular(7000.0, 1.0), _circular(R_GEO, -2.0)])
    P = np.tile(np.diag([1.0, 2.0, 1e-6, 2e-6]), (2, 1, 1))
    xp, Pp = ukf_predict(x, P, 0.0, UKFParams(q=0.0))
    np.testing.assert_allclose(xp, x, rtol=1e-14)
    np.testing.assert_allclose(Pp, P, rtol=1e-12, atol=1e-18)


def test_per_track_dt():
    x = np.array([_circular(7000.0, 1.0), _circular(R_GEO, -2.0)])
    P = np.tile(np.diag([1.0, 2.0, 1e-6, 2e-6]), (2, 1, 1))
    xp, Pp = ukf_predict(x, P, np.array([30.0, -600.0]), PARAMS)
    for i, dt in enumerate((30.0, -600.0)):
        xi, Pi = ukf_predict(x[i : i + 1], P[i : i + 1], dt, PARAMS)
        np.testing.assert_array_equal(xp[i], xi[0])
        np.testing.assert_array_equal(Pp[i], Pi[0])


def test_bearing_mean_on_the_circle_and_wrapped_innovation():
    """An object straight behind the sensor's -x axis: sigma bearings straddle +-pi."""
    x = np.array([[-8000.0, 0.0, 0.0, -7.0]])
    P = np.diag([1.0, 100.0, 1e-6, 1e-6])[None]
    s = np.array([[0.0, 0.0]])
    zhat, S, _ = predict_measurement(x, P, s, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, PARAMS)
    assert abs(abs(zhat[0, 1]) - np.pi) < 1e-9
    assert S[0, 1, 1] < 1e-4  # no 2 pi jump in the spread
    nu = innovation(np.array([[8000.0, -np.pi + 0.01]]), np.array([[8000.0, np.pi - 0.01]]))
    np.testing.assert_allclose(nu, [[0.0, 0.02]], atol=1e-12)


def test_rejects_bad_input():
    x = np.array([_circular(7000.0, 1.0)])
    P = np.diag([1.0, 1.0, 1e-6, 1e-6])[None]
    with pytest.raises(ValueError, match="positive definite"):
        ukf_predict(x, -P, DT)
    with pytest.raises(ValueError, match="shape"):
        ukf_predict(x[:, :2], P, DT)
    with pytest.raises(ValueError, match="sigma_bearing"):
        ukf_update(x, P, np.zeros((1, 2)), np.zeros((1, 2)), 0.05, np.inf)
    with pytest.raises(ValueError, match="alpha"):
        UKFParams(alpha=0.0)


def test_small_angle_atan_matches_numpy():
    t = np.linspace(-0.4374, 0.4374, 2001)
    got = np.array([atan_small(v) for v in t])
    np.testing.assert_allclose(got, np.arctan(t), rtol=4.5e-16, atol=1e-300)
    for c, d in [(1.0, 1.0), (0.1, -1.0), (-0.3, 1.0), (0.0, -1.0), (-1e-300, -1.0)]:
        assert angle_between(c, d) == pytest.approx(np.arctan2(c, d) if np.arctan2(c, d) != -np.pi else np.pi, rel=4.5e-16)


# ---------------------------------------------------------------- ssa.track.measurement
def test_wrap_angle_range():
    a = np.array([-3 * np.pi, -np.pi, -np.pi + 1e-9, 0.0, np.pi, 3 * np.pi, 7.0, -7.0])
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-15)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-14)
    assert wrap_angle(-np.pi) == np.pi and isinstance(wrap_angle(1.0), float)


def test_sample_measurements_noise_statistics():
    rng = np.random.default_rng(8)
    m = 20_000
    obj = np.tile([7000.0, 100.0], (m, 1))
    site = np.tile([6378.0, 0.0], (m, 1))
    true = range_bearing(obj, site)
    sr = np.where(np.arange(m) < m // 2, RADAR.sigma_range_km, OPTICAL.sigma_range_km)
    z = sample_measurements(obj, site, sr, RADAR.sigma_bearing_rad, rng)
    radar = slice(0, m // 2)
    dr = z[radar, 0] - true[radar, 0]
    db = wrap_angle(z[:, 1] - true[:, 1])
    assert abs(dr.mean()) < 4 * RADAR.sigma_range_km / np.sqrt(m / 2)
    assert dr.std() == pytest.approx(RADAR.sigma_range_km, rel=0.03)
    assert db.std() == pytest.approx(RADAR.sigma_bearing_rad, rel=0.03)
    assert np.isnan(z[m // 2 :, 0]).all() and not np.isnan(z[radar, 0]).any()
    with pytest.raises(ValueError, match="sigma_bearing"):
        sample_measurements(obj[:1], site[:1], 0.05, np.inf, rng)
    with pytest.raises(ValueError, match="sigma_range"):
        sample_measurements(obj[:1], site[:1], -1.0, 1e-3, rng)


def test_default_noise_constants():
    assert RADAR == (0.05, 5e-4) and OPTICAL.sigma_range_km == np.inf and OPTICAL.sigma_bearing_rad == 2e-5
    np.testing.assert_allclose(range_bearing(np.array([3.0, 4.0, 0.0, 0.0]), np.zeros(2)), [5.0, np.arctan2(4, 3)])
