"""Tracking kernels: one UKF step (ssa.track.ukf predict + update) over T tracks.

Figures are ms per step (predict by 60 s of two-body motion, then a range-bearing update)
for T tracks in one call: numba kernels over tracks for the sigma points, the unscented
transforms and the gain, ``orbits.twobody`` for the 9 T sigma-point propagations.
Baselines in the same run: filterpy's UnscentedKalmanFilter (one object per track, a
Python loop over tracks) on a few tracks, scaled to T; and a plain numpy version of the
same filter (batched ``np.linalg.cholesky``, einsum, arctan2). Goal: <= 10 ms for 1e4
tracks on this 2-core machine (one thread below ``ssa.track.ukf.PARALLEL_MIN``).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from benchmarks._timing import Result, best_time
from orbits.constants import MU_EARTH, R_EARTH
from orbits.twobody import propagate_states
from ssa.track.measurement import RADAR, range_bearing, wrap_angle
from ssa.track.tracks import escaped
from ssa.track.ukf import PARALLEL_MIN, UKFParams, process_noise, ukf_predict, ukf_update, weights

GOAL_MS = 10.0
R_MAX_DOMAIN = 44_164.0  # [km] the default grid's outer radius (GEO + 2,000 km)
DT = 60.0
NOTE = "2-core machine shared with other engineers: figures are noisy"
PARAMS = UKFParams()


def _tracks(n: int, rng: np.random.Generator):
    """Near-circular LEO to GEO tracks, 1 km / 1 m/s covariances, ground sensors, z."""
    rad = rng.uniform(R_EARTH + 300.0, 42_500.0, n)
    ang = rng.uniform(0.0, 2 * np.pi, n)
    vc = np.sqrt(MU_EARTH / rad) * rng.uniform(0.98, 1.02, n)
    x = np.column_stack([rad * np.cos(ang), rad * np.sin(ang), -vc * np.sin(ang), vc * np.cos(ang)])
    P = np.tile(np.diag([1.0, 1.0, 1e-6, 1e-6]), (n, 1, 1))
    lon = ang + rng.uniform(-0.5, 0.5, n)
    sensor = R_EARTH * np.column_stack([np.cos(lon), np.sin(lon)])
    r1, _ = propagate_states(x[:, :2], x[:, 2:], DT)
    z = range_bearing(r1, sensor) + rng.standard_normal((n, 2)) * [RADAR.sigma_range_km, RADAR.sigma_bearing_rad]
    return x, P, sensor, z


def _step(x, P, sensor, z):
    xp, Pp = ukf_predict(x, P, DT, PARAMS)
    return ukf_update(xp, Pp, z, sensor, RADAR.sigma_range_km, RADAR.sigma_bearing_rad, PARAMS)


# ---------------------------------------------------------------- plain numpy baseline
def _numpy_sigmas(x, P, c):
    L = np.linalg.cholesky(P)  # (T, 4, 4)
    d = c * np.swapaxes(L, 1, 2)  # rows = columns of L
    return np.concatenate([x[:, None], x[:, None] + d, x[:, None] - d], axis=1)  # (T, 9, 4)


def _numpy_step(x, P, sensor, z):
    """The same UKF step written with batched numpy (no numba of its own)."""
    T = x.shape[0]
    wm, wc = weights(PARAMS)
    c = np.sqrt(4 + PARAMS.lam)
    X = _numpy_sigmas(x, P, c).reshape(-1, 4)
    r, v = propagate_states(X[:, :2], X[:, 2:], DT)
    X = np.concatenate([r, v], axis=1).reshape(T, 9, 4)
    xp = np.einsum("j,tji->ti", wm, X)
    D = X - xp[:, None]
    Pp = np.einsum("j,tji,tjk->tik", wc, D, D) + process_noise(DT, PARAMS.q)
    Y = _numpy_sigmas(xp, Pp, c)
    d = Y[..., :2] - sensor[:, None]
    rho = np.hypot(d[..., 0], d[..., 1])
    b = np.arctan2(d[..., 1], d[..., 0])
    zr = rho @ wm
    zb = np.arctan2(np.sin(b) @ wm, np.cos(b) @ wm)
    dz = np.stack([rho - zr[:, None], wrap_angle(b - zb[:, None])], axis=-1)
    S = np.einsum("j,tji,tjk->tik", wc, dz, dz) + np.diag([RADAR.sigma_range_km**2, RADAR.sigma_bearing_rad**2])
    Pxz = np.einsum("j,tji,tjk->tik", wc, Y - xp[:, None], dz)
    K = np.swapaxes(np.linalg.solve(S, np.swapaxes(Pxz, 1, 2)), 1, 2)
    nu = np.stack([z[:, 0] - zr, wrap_angle(z[:, 1] - zb)], axis=-1)
    x_new = xp + np.einsum("tij,tj->ti", K, nu)
    P_new = Pp - K @ S @ np.swapaxes(K, 1, 2)
    return x_new, 0.5 * (P_new + np.swapaxes(P_new, 1, 2))


# ---------------------------------------------------------------- filterpy baseline
def _filterpy_per_track(x, P, sensor, z) -> float:
    """Seconds per track of one filterpy predict + update (Python loop over tracks)."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    def fx(s, dt):
        r, v = propagate_states(s[None, :2], s[None, 2:], dt)
        return np.concatenate([r[0], v[0]])

    def z_mean(sig, wm):
        return np.array([sig[:, 0] @ wm, np.arctan2(np.sin(sig[:, 1]) @ wm, np.cos(sig[:, 1]) @ wm)])

    def residual(a, b):
        d = np.asarray(a, dtype=float) - b
        d[1] = wrap_angle(d[1])
        return d

    pts = MerweScaledSigmaPoints(4, alpha=PARAMS.alpha, beta=PARAMS.beta, kappa=PARAMS.kappa)
    filters = []
    for i in range(x.shape[0]):
        f = UnscentedKalmanFilter(4, 2, DT, lambda s, site: range_bearing(s, site), fx, pts,
                                  z_mean_fn=z_mean, residual_z=residual)
        f.Q = process_noise(DT, PARAMS.q)
        f.R = np.diag([RADAR.sigma_range_km**2, RADAR.sigma_bearing_rad**2])
        filters.append(f)

    def run():
        for i, f in enumerate(filters):
            f.x = x[i].copy()
            f.P = P[i].copy()
            f.predict()
            f.update(z[i], site=sensor[i])

    run()
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best / x.shape[0]


def run(quick: bool) -> list[Result]:
    rng = np.random.default_rng(7)
    sizes = [10**3, 10**4] if quick else [10**3, 10**4, 10**5]
    per_track_fp = _filterpy_per_track(*_tracks(20 if quick else 50, rng))
    out = []
    for n in sizes:
        data = _tracks(n, rng)
        fast = best_time(lambda: _step(*data), repeat=10 if n <= 10**4 else 3) * 1e3
        ref = best_time(lambda: _numpy_step(*data), repeat=3) * 1e3
        at_goal = n == 10**4
        out.append(
            Result(
                name=f"UKF predict + update, {n:.0e} tracks",
                value=fast,
                unit="ms/step",
                baseline=ref,
                baseline_name="the same filter in batched numpy",
                goal=f"<= {GOAL_MS:.0f} ms" if at_goal else "",
                met=(fast <= GOAL_MS) if at_goal else None,
                note=f"filterpy UnscentedKalmanFilter loop, scaled from a few tracks: "
                f"{per_track_fp * n * 1e3:.4g} ms ({per_track_fp * n * 1e3 / fast:.0f}x); " + NOTE,
            )
        )
    # the escape test every predict runs first (ssa.track.tracks.escaped), against the UKF step
    n = 10**4
    x, P, sensor, z = _tracks(n, rng)
    esc = best_time(lambda: escaped(x, P, R_MAX_DOMAIN, MU_EARTH)) * 1e3
    ukf = best_time(lambda: _step(x, P, sensor, z), repeat=5) * 1e3
    out.append(Result(name=f"escape test, {n:.0e} tracks", value=esc, unit="ms/step", baseline=ukf,
                      baseline_name="UKF predict + update of the same tracks", note=NOTE))
    # the tracker predicts each track from its last update (ssa.sim.tracking): coasting tracks
    # propagate over hours at once, which the universal-variable solver takes more iterations for
    dts = rng.uniform(DT, 86_164.0, n)
    coast = best_time(lambda: ukf_predict(x, P, dts, PARAMS), repeat=5) * 1e3
    step = best_time(lambda: ukf_predict(x, P, DT, PARAMS), repeat=5) * 1e3
    out.append(Result(name=f"UKF predict over coasts of 60 s to 1 day, {n:.0e} tracks", value=coast,
                      unit="ms/step", baseline=step, baseline_name="the same predict over 60 s", note=NOTE))
    # above ssa.track.ukf.PARALLEL_MIN (about 29,000 tracks) a step uses both cores:
    # the largest size forced onto one thread, against both
    n = sizes[-1] if sizes[-1] * 9 >= PARALLEL_MIN else 10**5
    data = _tracks(n, rng)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = best_time(lambda: _step(*data), repeat=3) * 1e3
    finally:
        numba.set_num_threads(threads)
    both = best_time(lambda: _step(*data), repeat=3) * 1e3
    out.append(
        Result(
            name=f"UKF predict + update, {n:.0e} tracks, {threads} threads vs 1",
            value=both,
            unit="ms/step",
            baseline=one,
            baseline_name="same kernels on 1 thread",
            note=NOTE,
        )
    )
    return out
