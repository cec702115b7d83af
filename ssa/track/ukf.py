"""An unscented Kalman filter vectorised over T tracks on planar Keplerian dynamics.

State x = [x, y, vx, vy] (km, km/s), planar Earth-centred inertial; covariance (4, 4).
Dynamics: two-body motion (``orbits.twobody``) plus white-noise acceleration of spectral
density q [km^2/s^3] per axis. Measurement: z = [range km, bearing rad] from a sensor at
a known inertial position (``ssa.track.measurement``); sigma_range = inf marks an
angles-only track, updated with its bearing row alone (one degree of freedom).

Sigma points: Van der Merwe's scaled set (Van der Merwe 2004; Wan & Van der Merwe 2000),
2n + 1 = 9 points x +- sqrt(n + lambda) L[:, k] with P = L L^T (Cholesky),
lambda = alpha^2 (n + kappa) - n: the same points and weights as filterpy's
``MerweScaledSigmaPoints``, and the same predict / update sequence as its
``UnscentedKalmanFilter`` (the measurement sigma points are redrawn from the predicted
mean and covariance). The measurement mean takes the bearing on the circle
(atan2 of the weighted sums of sin and cos), residuals wrap the bearing to (-pi, pi].

Angles-only rows are updated with the 2 x 2 algebra under a mask: the range row of the
innovation and of the cross covariance is 0 and S = diag(1, S_bb) there, so the gain's
range column is 0 and x, P and the NIS equal the 1-D bearing update exactly.

The covariance update is P - K S K^T written as P - K Pxz^T and symmetrised; it is the
Schur complement of a positive semi-definite joint covariance when Wc[1:] >= 0 and
Wc[0] >= 0 (alpha = 1, beta = 2 gives Wc[0] = 2), so it stays positive definite.

The hot loops are numba kernels over tracks (hand-written 4 x 4 Cholesky), run on one
thread below ``PARALLEL_MIN`` work elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from orbits.parallel import run_kernel, threads_for
from orbits.constants import MU_EARTH
from orbits.twobody import propagate_components

__all__ = ["N_STATE", "PARALLEL_MIN", "UKFParams", "UpdateResult", "innovation", "predict_measurement",
           "process_noise", "sigma_points", "ukf_predict", "ukf_update", "weights"]

N_STATE = 4
N_SIGMA = 2 * N_STATE + 1
PARALLEL_MIN = 2**18
"""Below this many work elements (tracks x 9 sigma points, about 29,000 tracks) a filter
step runs on one thread. Higher than ``orbits``' 8192: a step launches six parallel
regions, and on this 2-core machine shared with other processes 1e4 tracks took
6 ms on one thread against 34-40 ms on two (benchmarks/bench_tracking.py)."""

_JIT_INLINE = dict(inline="always", error_model="numpy", fastmath=False)
_JIT_KERNEL = dict(parallel=True, error_model="numpy", fastmath=False, cache=True)


@dataclass(frozen=True)
class UKFParams:
    """Sigma-point scaling and process noise.

    alpha (> 0), beta, kappa: Van der Merwe's parameters (alpha = 1, kappa = 0 puts the
    points at +- 2 sigma with Wm[0] = 0, Wc[0] = 2); q: white-noise acceleration
    spectral density [km^2/s^3] per axis (>= 0); mu: gravitational parameter [km^3/s^2].
    """

    alpha: float = 1.0
    beta: float = 2.0
    kappa: float = 0.0
    q: float = 1e-12
    mu: float = MU_EARTH

    def __post_init__(self):
        if not (math.isfinite(self.alpha) and self.alpha > 0.0):
            raise ValueError(f"alpha must be finite and > 0; got {self.alpha!r}")
        if not (math.isfinite(self.kappa) and N_STATE + self.kappa > 0.0):
            raise ValueError(f"kappa must be finite and > -{N_STATE}; got {self.kappa!r}")
        if not math.isfinite(self.beta):
            raise ValueError(f"beta must be finite; got {self.beta!r}")
        if not (math.isfinite(self.q) and self.q >= 0.0):
            raise ValueError(f"q must be finite and >= 0 [km^2/s^3]; got {self.q!r}")
        if not (math.isfinite(self.mu) and self.mu > 0.0):
            raise ValueError(f"mu must be finite and > 0 [km^3/s^2]; got {self.mu!r}")

    @property
    def lam(self) -> float:
        """lambda = alpha^2 (n + kappa) - n."""
        return self.alpha**2 * (N_STATE + self.kappa) - N_STATE


@dataclass(frozen=True)
class UpdateResult:
    """Output of :func:`ukf_update` (T tracks)."""

    x: np.ndarray
    """updated states (T, 4) [km, km/s]"""
    P: np.ndarray
    """updated covariances (T, 4, 4)"""
    innovation: np.ndarray
    """z - z_hat (T, 2) [km, rad], bearing wrapped; range 0 on angles-only rows"""
    S: np.ndarray
    """innovation covariances (T, 2, 2); diag(1, S_bb) on angles-only rows"""
    nis: np.ndarray
    """normalised innovation squared nu^T S^-1 nu (T,)"""
    dof: np.ndarray
    """degrees of freedom of the NIS (T,) int: 2, or 1 for angles-only rows"""


def weights(params: UKFParams = UKFParams()) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance weights (Wm (9,), Wc (9,)) of the scaled sigma points."""
    lam = params.lam
    c = 0.5 / (N_STATE + lam)
    wm = np.full(N_SIGMA, c)
    wc = np.full(N_SIGMA, c)
    wm[0] = lam / (N_STATE + lam)
    wc[0] = wm[0] + 1.0 - params.alpha**2 + params.beta
    return wm, wc


def process_noise(dt, q: float) -> np.ndarray:
    """Discrete white-noise-acceleration covariance: q [[dt^3/3, dt^2/2], [dt^2/2, dt]]
    per axis in the state order [x, y, vx, vy]; (4, 4) for scalar dt [s], (T, 4, 4) for (T,)."""
    dt = np.asarray(dt, dtype=np.float64)
    a = np.abs(dt)  # the noise accumulated over |dt| (also for a backward step)
    Q = np.zeros(dt.shape + (4, 4))
    for i in range(2):
        Q[..., i, i] = q * a**3 / 3.0
        Q[..., i, i + 2] = Q[..., i + 2, i] = q * dt * a / 2.0
        Q[..., i + 2, i + 2] = q * a
    return Q


# ------------------------------------------------------------------ numba kernels
# fdlibm s_atan.c: atan(t) = t - t (s1 + s2) for |t| < 7/16, within 1 ulp
_AT = (
    3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
    -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
    6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
    -3.65315727442169155270e-02, 1.62858201153657823623e-02,
)
ATAN_SMALL = 0.4375


@numba.njit(**_JIT_INLINE)
def atan_small(t):
    """atan(t) for |t| < 7/16 (fdlibm's polynomial; no libm call)."""
    z = t * t
    w = z * z
    s1 = z * (_AT[0] + w * (_AT[2] + w * (_AT[4] + w * (_AT[6] + w * (_AT[8] + w * _AT[10])))))
    s2 = w * (_AT[1] + w * (_AT[3] + w * (_AT[5] + w * (_AT[7] + w * _AT[9]))))
    return t - t * (s1 + s2)


@numba.njit(**_JIT_INLINE)
def angle_between(c, d):
    """atan2(c, d) in (-pi, pi]: the polynomial when d > 0 and |c| < 7/16 d (angles
    under 23.6 deg, the usual sigma-point spread), libm's atan2 otherwise."""
    if d > 0.0 and abs(c) < ATAN_SMALL * d:
        return atan_small(c / d)
    a = math.atan2(c, d)
    return math.pi if a == -math.pi else a


@numba.njit(**_JIT_INLINE)
def chol4(P, t):
    """Lower Cholesky factor of P[t] (4, 4) from its lower triangle: 10 entries and ok."""
    l00 = math.sqrt(P[t, 0, 0])
    l10 = P[t, 1, 0] / l00
    l20 = P[t, 2, 0] / l00
    l30 = P[t, 3, 0] / l00
    d1 = P[t, 1, 1] - l10 * l10
    l11 = math.sqrt(d1)
    l21 = (P[t, 2, 1] - l20 * l10) / l11
    l31 = (P[t, 3, 1] - l30 * l10) / l11
    d2 = P[t, 2, 2] - l20 * l20 - l21 * l21
    l22 = math.sqrt(d2)
    l32 = (P[t, 3, 2] - l30 * l20 - l31 * l21) / l22
    d3 = P[t, 3, 3] - l30 * l30 - l31 * l31 - l32 * l32
    l33 = math.sqrt(d3)
    ok = (P[t, 0, 0] > 0.0) & (d1 > 0.0) & (d2 > 0.0) & (d3 > 0.0)
    return l00, l10, l20, l30, l11, l21, l31, l22, l32, l33, ok


@numba.njit(**_JIT_INLINE)
def column(j, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33):
    """Column j (0..3) of the lower factor L."""
    if j == 0:
        return l00, l10, l20, l30
    if j == 1:
        return 0.0, l11, l21, l31
    if j == 2:
        return 0.0, 0.0, l22, l32
    return 0.0, 0.0, 0.0, l33


@numba.njit(**_JIT_KERNEL)
def sigma_kernel(x, P, c, out, bad):
    """Sigma points of tracks x (T, 4), P (T, 4, 4) into out (4, 9 T): point j of track t
    at column 9 t + j; j = 0 the mean, 1..4 x + c L[:, j-1], 5..8 x - c L[:, j-5]."""
    for t in numba.prange(x.shape[0]):
        l00, l10, l20, l30, l11, l21, l31, l22, l32, l33, ok = chol4(P, t)
        bad[t] = not ok
        b = N_SIGMA * t
        for i in range(4):
            out[i, b] = x[t, i]
        for k in range(4):
            a0, a1, a2, a3 = column(k, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33)
            out[0, b + 1 + k] = x[t, 0] + c * a0
            out[1, b + 1 + k] = x[t, 1] + c * a1
            out[2, b + 1 + k] = x[t, 2] + c * a2
            out[3, b + 1 + k] = x[t, 3] + c * a3
            out[0, b + 5 + k] = x[t, 0] - c * a0
            out[1, b + 5 + k] = x[t, 1] - c * a1
            out[2, b + 5 + k] = x[t, 2] - c * a2
            out[3, b + 5 + k] = x[t, 3] - c * a3


@numba.njit(**_JIT_KERNEL)
def state_ut_kernel(sig, wm, wc, dt, q, x_out, P_out):
    """Unscented transform of propagated points sig (4, 9 T) plus process noise Q(dt[t], q)."""
    for t in numba.prange(x_out.shape[0]):
        b = N_SIGMA * t
        for i in range(4):
            s = 0.0
            for j in range(N_SIGMA):
                s += wm[j] * sig[i, b + j]
            x_out[t, i] = s
        for i in range(4):
            for k in range(i + 1):
                s = 0.0
                for j in range(N_SIGMA):
                    s += wc[j] * (sig[i, b + j] - x_out[t, i]) * (sig[k, b + j] - x_out[t, k])
                P_out[t, i, k] = s
                P_out[t, k, i] = s
        h = dt[t]
        a = abs(h)
        for i in range(2):
            P_out[t, i, i] += q * a * a * a / 3.0
            P_out[t, i + 2, i + 2] += q * a
            P_out[t, i, i + 2] += q * h * a / 2.0
            P_out[t, i + 2, i] += q * h * a / 2.0


@numba.njit(**_JIT_INLINE)
def point_position(x, t, j, c, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33):
    """Position (px, py) of sigma point j of track t."""
    if j == 0:
        return x[t, 0], x[t, 1]
    k = (j - 1) % 4
    s = c if j <= 4 else -c
    a0, a1, _, _ = column(k, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33)
    return x[t, 0] + s * a0, x[t, 1] + s * a1


@numba.njit(**_JIT_KERNEL)
def measurement_kernel(x, P, sensor, sr, sb, c, wm, wc, zhat, S, Pxz, bad):
    """Predicted measurement mean zhat (T, 2), S (T, 2, 2), Pxz (T, 4, 2) of tracks (x, P)."""
    for t in numba.prange(x.shape[0]):
        l00, l10, l20, l30, l11, l21, l31, l22, l32, l33, ok = chol4(P, t)
        bad[t] = not ok
        sx = sensor[t, 0]
        sy = sensor[t, 1]
        rho_m = 0.0
        sin_m = 0.0
        cos_m = 0.0
        for j in range(N_SIGMA):
            px, py = point_position(x, t, j, c, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33)
            dx = px - sx
            dy = py - sy
            rho = math.sqrt(dx * dx + dy * dy)
            rho_m += wm[j] * rho
            sin_m += wm[j] * dy / rho
            cos_m += wm[j] * dx / rho
        b_m = math.atan2(sin_m, cos_m)
        cb = math.cos(b_m)
        snb = math.sin(b_m)
        s00 = 0.0
        s01 = 0.0
        s11 = 0.0
        # g_i0, g_i1: sum over k of L[i, k] (dz_k+ - dz_k-), range and bearing
        g00 = g10 = g20 = g30 = g01 = g11 = g21 = g31 = 0.0
        for j in range(N_SIGMA):
            px, py = point_position(x, t, j, c, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33)
            dx = px - sx
            dy = py - sy
            rho = math.sqrt(dx * dx + dy * dy)
            # bearing residual to the mean direction, in (-pi, pi]: atan2 of the rotated vector
            db = angle_between(dy * cb - dx * snb, dx * cb + dy * snb)
            dr = rho - rho_m
            s00 += wc[j] * dr * dr
            s01 += wc[j] * dr * db
            s11 += wc[j] * db * db
            if j > 0:
                sgn = 1.0 if j <= 4 else -1.0
                a0, a1, a2, a3 = column((j - 1) % 4, l00, l10, l20, l30, l11, l21, l31, l22, l32, l33)
                g00 += sgn * a0 * dr
                g10 += sgn * a1 * dr
                g20 += sgn * a2 * dr
                g30 += sgn * a3 * dr
                g01 += sgn * a0 * db
                g11 += sgn * a1 * db
                g21 += sgn * a2 * db
                g31 += sgn * a3 * db
        angles_only = sr[t] == math.inf
        w = wc[1] * c
        wr = 0.0 if angles_only else w
        Pxz[t, 0, 0] = wr * g00
        Pxz[t, 1, 0] = wr * g10
        Pxz[t, 2, 0] = wr * g20
        Pxz[t, 3, 0] = wr * g30
        Pxz[t, 0, 1] = w * g01
        Pxz[t, 1, 1] = w * g11
        Pxz[t, 2, 1] = w * g21
        Pxz[t, 3, 1] = w * g31
        zhat[t, 0] = math.nan if angles_only else rho_m
        zhat[t, 1] = b_m
        S[t, 0, 0] = 1.0 if angles_only else s00 + sr[t] * sr[t]
        S[t, 0, 1] = 0.0 if angles_only else s01
        S[t, 1, 0] = S[t, 0, 1]
        S[t, 1, 1] = s11 + sb[t] * sb[t]


@numba.njit(**_JIT_KERNEL)
def gain_kernel(x, P, nu, S, Pxz, x_out, P_out, nis):
    """x + K nu, P - K Pxz^T (symmetrised), nu^T S^-1 nu with K = Pxz S^-1 (2 x 2 inverse)."""
    for t in numba.prange(x.shape[0]):
        det = S[t, 0, 0] * S[t, 1, 1] - S[t, 0, 1] * S[t, 1, 0]
        i00 = S[t, 1, 1] / det
        i01 = -S[t, 0, 1] / det
        i11 = S[t, 0, 0] / det
        n0 = nu[t, 0]
        n1 = nu[t, 1]
        nis[t] = n0 * (i00 * n0 + i01 * n1) + n1 * (i01 * n0 + i11 * n1)
        for i in range(4):
            ki0 = Pxz[t, i, 0] * i00 + Pxz[t, i, 1] * i01
            ki1 = Pxz[t, i, 0] * i01 + Pxz[t, i, 1] * i11
            x_out[t, i] = x[t, i] + ki0 * n0 + ki1 * n1
            for k in range(i + 1):
                # (K Pxz^T)_ik = Pxz_i S^-1 Pxz_k^T, symmetric by construction
                v = P[t, i, k] - (ki0 * Pxz[t, k, 0] + ki1 * Pxz[t, k, 1])
                P_out[t, i, k] = v
                P_out[t, k, i] = v


# ------------------------------------------------------------------ checks
def _state(x, P):
    x = np.ascontiguousarray(x, dtype=np.float64)
    P = np.ascontiguousarray(P, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != N_STATE:
        raise ValueError(f"x must have shape (T, 4) [km, km/s]; got {x.shape}")
    if P.shape != x.shape + (N_STATE,):
        raise ValueError(f"P must have shape {x.shape + (N_STATE,)} for x of shape {x.shape}; got {P.shape}")
    if not (np.isfinite(x).all() and np.isfinite(P).all()):
        raise ValueError("x and P must be finite")
    return x, P


def _not_pd(bad):
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"P[{i}] is not positive definite (Cholesky failed); {int(bad.sum())} track(s) affected")


def _per_track(name, a, t, shape=()):
    a = np.asarray(a, dtype=np.float64)
    try:
        return np.ascontiguousarray(np.broadcast_to(a, (t,) + shape))
    except ValueError:
        raise ValueError(f"{name} must have shape {(t,) + shape} or broadcast to it; got {a.shape}") from None


def _sigmas(params):
    return math.sqrt(N_STATE + params.lam)


# ------------------------------------------------------------------ public API
def sigma_points(x, P, params: UKFParams = UKFParams()) -> np.ndarray:
    """Sigma points (T, 9, 4) of tracks x (T, 4), P (T, 4, 4), in filterpy's order
    (mean, then x + sqrt(n + lambda) L[:, k] for k = 0..3, then the minus points)."""
    x, P = _state(x, P)
    T = x.shape[0]
    out = np.empty((N_STATE, N_SIGMA * T))
    bad = np.empty(T, dtype=np.bool_)
    run_kernel(sigma_kernel, T * N_SIGMA, x, P, _sigmas(params), out, bad, minimum=PARALLEL_MIN)
    _not_pd(bad)
    return out.T.reshape(T, N_SIGMA, N_STATE)


def ukf_predict(x, P, dt, params: UKFParams = UKFParams()) -> tuple[np.ndarray, np.ndarray]:
    """Predicted (x_pred (T, 4), P_pred (T, 4, 4)) after dt [s] (scalar or (T,), any sign).

    Each sigma point moves by two-body motion; P_pred adds ``process_noise(dt, q)``.
    Raises ValueError for bad shapes, non-finite input or a covariance that is not
    positive definite.
    """
    x, P = _state(x, P)
    T = x.shape[0]
    dt = _per_track("dt", dt, T)
    if not np.isfinite(dt).all():
        raise ValueError("dt must be finite [s]")
    sig = np.empty((N_STATE, N_SIGMA * T))
    bad = np.empty(T, dtype=np.bool_)
    wm, wc = weights(params)
    x_pred = np.empty_like(x)
    P_pred = np.empty_like(P)
    with threads_for(T * N_SIGMA, PARALLEL_MIN):  # the propagation kernels of orbits.twobody too
        sigma_kernel(x, P, _sigmas(params), sig, bad)
        _not_pd(bad)
        prop = propagate_components(sig, np.repeat(dt, N_SIGMA), params.mu, out=sig)  # in place
        state_ut_kernel(prop, wm, wc, dt, float(params.q), x_pred, P_pred)
    return x_pred, P_pred


def _noise(sigma_range, sigma_bearing, T):
    sr = _per_track("sigma_range", sigma_range, T)
    sb = _per_track("sigma_bearing", sigma_bearing, T)
    if not ((sr > 0).all() and (np.isfinite(sr) | np.isposinf(sr)).all()):
        raise ValueError("sigma_range must be > 0 [km] (inf for angles only)")
    if not ((sb > 0).all() and np.isfinite(sb).all()):
        raise ValueError("sigma_bearing must be finite and > 0 [rad]")
    return sr, sb


def predict_measurement(x_pred, P_pred, sensor_r, sigma_range, sigma_bearing, params: UKFParams = UKFParams()):
    """Predicted measurement of T tracks: (z_hat (T, 2), S (T, 2, 2), Pxz (T, 4, 2)).

    sensor_r (T, 2) [km] inertial sensor positions at the measurement time;
    sigma_range (T,) [km] (inf: angles only) and sigma_bearing (T,) [rad], or scalars.
    z_hat's bearing is the circular mean; angles-only rows have z_hat[:, 0] = nan,
    S[:, 0, 0] = 1, S[:, 0, 1] = S[:, 1, 0] = 0 and Pxz[:, :, 0] = 0.
    """
    x_pred, P_pred = _state(x_pred, P_pred)
    T = x_pred.shape[0]
    sensor = _per_track("sensor_r", sensor_r, T, (2,))
    sr, sb = _noise(sigma_range, sigma_bearing, T)
    wm, wc = weights(params)
    zhat = np.empty((T, 2))
    S = np.empty((T, 2, 2))
    Pxz = np.empty((T, N_STATE, 2))
    bad = np.empty(T, dtype=np.bool_)
    run_kernel(measurement_kernel, T * N_SIGMA, x_pred, P_pred, sensor, sr, sb, _sigmas(params), wm, wc, zhat, S, Pxz,
               bad, minimum=PARALLEL_MIN)
    _not_pd(bad)
    return zhat, S, Pxz


def innovation(z, z_hat) -> np.ndarray:
    """z - z_hat (T, 2): bearing wrapped to (-pi, pi]; range 0 where z_hat's range is nan
    (angles-only rows, whose z range is nan or ignored)."""
    z = np.asarray(z, dtype=np.float64)
    z_hat = np.asarray(z_hat, dtype=np.float64)
    ao = np.isnan(z_hat[..., 0])
    nu = np.empty(np.broadcast_shapes(z.shape, z_hat.shape))
    nu[..., 0] = np.where(ao, 0.0, z[..., 0] - np.where(ao, 0.0, z_hat[..., 0]))
    d = z[..., 1] - z_hat[..., 1]
    nu[..., 1] = np.pi - np.mod(np.pi - d, 2.0 * np.pi)
    return nu


def ukf_update(x_pred, P_pred, z, sensor_r, sigma_range, sigma_bearing, params: UKFParams = UKFParams()) -> UpdateResult:
    """Measurement update of T tracks with z (T, 2) [km, rad] from sensors at sensor_r (T, 2).

    Range-bearing and angles-only (sigma_range = inf, z range ignored) rows in one call.
    Returns :class:`UpdateResult` (x, P, innovation, S, nis, dof).
    """
    x_pred, P_pred = _state(x_pred, P_pred)
    T = x_pred.shape[0]
    z = np.asarray(z, dtype=np.float64)
    if z.shape != (T, 2):
        raise ValueError(f"z must have shape ({T}, 2) [km, rad]; got {z.shape}")
    zhat, S, Pxz = predict_measurement(x_pred, P_pred, sensor_r, sigma_range, sigma_bearing, params)
    nu = innovation(z, zhat)
    x = np.empty_like(x_pred)
    P = np.empty_like(P_pred)
    nis = np.empty(T)
    run_kernel(gain_kernel, T * N_SIGMA, x_pred, P_pred, nu, S, Pxz, x, P, nis, minimum=PARALLEL_MIN)
    dof = np.where(np.isnan(zhat[:, 0]), 1, 2)
    return UpdateResult(x=x, P=P, innovation=nu, S=S, nis=nis, dof=dof)
