"""How far the planar projection drifts from SGP4: Earth-fixed longitude and cell over a horizon.

For each object: the planar Keplerian object of :func:`ssa.catalog.project` at the epoch
is propagated with ``orbits.population.OrbitPopulation`` and compared, every ``step_s``,
with SGP4 itself (TEME -> ITRS with astropy, offline). Figures per object: the largest
|Earth-fixed longitude error| over each horizon [deg], the radius error [km], and, given
a grid (anything with ``cell_of(points (..., 2)) -> cells``, e.g. ``ssa.domain.PolarGrid``),
whether the planar object's cell ever differs from the SGP4 object's cell, and in what
fraction of the samples. Two references for "the SGP4 object's cell": its geocentric
distance at its Earth-fixed longitude (``cell_sphere``, the convention of the
projection) and the plain projection of its position onto the equatorial plane
(``cell_plane``, radius r cos(latitude)).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from orbits.population import OrbitPopulation
from ssa.catalog.projection import jd_pair, project, teme_states, teme_to_itrs

_TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class ProjectionError:
    """Per-object figures (arrays (N,)) for each horizon in ``horizons_days``.

    ``lon_err_deg[h]``: max |longitude error| within horizon h [deg];
    ``radius_err_km[h]``: max |planar radius - SGP4 |r|| [km];
    ``cell_sphere_differs[h]`` / ``cell_plane_differs[h]``: the cell ever differs (bool);
    ``cell_sphere_fraction[h]`` / ``cell_plane_fraction[h]``: fraction of samples where it does.
    ``ok``: projected (rejected objects have NaN figures).
    """

    ids: np.ndarray
    names: list
    inclination_deg: np.ndarray
    ok: np.ndarray
    horizons_days: tuple[float, ...]
    lon_err_deg: dict
    radius_err_km: dict
    cell_sphere_differs: dict
    cell_plane_differs: dict
    cell_sphere_fraction: dict
    cell_plane_fraction: dict
    step_s: float


def _series(satrecs, epoch, t_s, grid, theta_e0=None):
    """Longitude errors (N, T) [rad], radius errors (N, T) [km], cell masks (N, T) of N objects at one epoch."""
    import astropy.units as u

    proj = project(satrecs, epoch, theta_e0=theta_e0)
    n, t = len(satrecs), len(t_s)
    lon_err = np.full((n, t), np.nan)
    rad_err = np.full((n, t), np.nan)
    cs = np.zeros((n, t), dtype=bool)
    cp = np.zeros((n, t), dtype=bool)
    ok = proj.ok
    if not ok.any():
        return proj, lon_err, rad_err, cs, cp
    times = epoch + t_s * u.s
    jd1, jd2 = jd_pair(times)
    good = [s for s, k in zip(satrecs, ok) if k]
    err, r, _v = teme_states(good, jd1, jd2)
    r_itrs = teme_to_itrs(r, times)
    lon_s = np.arctan2(r_itrs[..., 1], r_itrs[..., 0])
    rad_s = np.linalg.norm(r_itrs, axis=-1)
    pop = OrbitPopulation(proj.a_km[ok], proj.e[ok], proj.omega_rad[ok], proj.M0_rad[ok], min_perigee_alt=None)
    rp, _ = pop.propagate(t_s)
    theta = proj.theta_e0 + 7.2921150e-5 * t_s
    lon_p = np.arctan2(rp[..., 1], rp[..., 0]) - theta
    d = np.angle(np.exp(1j * (lon_p - lon_s)))
    d[err != 0] = np.nan
    lon_err[ok] = d
    rad_err[ok] = np.hypot(rp[..., 0], rp[..., 1]) - rad_s
    if grid is not None:
        c_p = grid.cell_of(np.stack([np.cos(lon_p), np.sin(lon_p)], -1) * np.hypot(rp[..., 0], rp[..., 1])[..., None])
        c_sphere = grid.cell_of(np.stack([np.cos(lon_s), np.sin(lon_s)], -1) * rad_s[..., None])
        c_plane = grid.cell_of(r_itrs[..., :2])
        cs[ok] = c_p != c_sphere
        cp[ok] = c_p != c_plane
    return proj, lon_err, rad_err, cs, cp


#: bounds of the comparison: horizons [days], sample step [s], samples per object
MAX_HORIZON_DAYS = 3660.0
STEP_S_RANGE = (1.0, 86400.0)
MAX_SAMPLES = 200_000


def check_sampling(horizons_days, step_s) -> None:
    """ValueError naming ``horizons_days`` or ``step_s`` unless every horizon is in (0,
    MAX_HORIZON_DAYS] days, the step in STEP_S_RANGE [s] and the samples per object at
    most MAX_SAMPLES."""
    import math

    hs = list(horizons_days)
    bad = [h for h in hs if not (isinstance(h, (int, float)) and 0 < h <= MAX_HORIZON_DAYS)] if hs else ["(none)"]
    if bad:
        raise ValueError(f"horizons_days: {bad[0]!r}; expected horizons in (0, {MAX_HORIZON_DAYS:g}] days")
    lo, hi = STEP_S_RANGE
    if not (isinstance(step_s, (int, float)) and math.isfinite(step_s) and lo <= step_s <= hi):
        raise ValueError(f"step_s: {step_s!r}; expected a sample step in [{lo:g}, {hi:g}] s")
    n = max(hs) * 86400.0 / step_s
    if n > MAX_SAMPLES:
        raise ValueError(f"step_s: {step_s:g} s over {max(hs):g} days is {n:.3g} samples per object; expected at "
                         f"most {MAX_SAMPLES} (a longer step or a shorter horizon)")


def projection_error(satrecs, epoch=None, *, horizons_days=(1.0, 7.0), step_s: float = 600.0, grid=None,
                     ids=None, names=None) -> ProjectionError:
    """Planar propagation vs SGP4 for N element sets over the given horizons.

    epoch : astropy Time (all objects projected there), or None: each object at its own
        element epoch (the best case of the mapping, no SGP4 extrapolation before it)
    """
    check_sampling(horizons_days, step_s)
    satrecs = list(satrecs)
    n = len(satrecs)
    span = max(horizons_days)
    t_s = np.arange(0.0, span * 86400.0 + 0.5 * step_s, step_s)
    if epoch is not None:
        proj, lon_err, rad_err, cs, cp = _series(satrecs, epoch, t_s, grid)
        ok = proj.ok
        inc = proj.inclination_rad
    else:
        from astropy.time import Time

        parts = [_series([s], Time(s.jdsatepoch, s.jdsatepochF, format="jd", scale="utc"), t_s, grid)
                 for s in satrecs]
        ok = np.array([p[0].ok[0] for p in parts], dtype=bool)
        inc = np.array([p[0].inclination_rad[0] for p in parts])
        lon_err, rad_err, cs, cp = (np.concatenate([p[i] for p in parts]) if parts else np.zeros((0, len(t_s)))
                                    for i in (1, 2, 3, 4))
    out = {k: {} for k in ("lon", "rad", "csd", "cpd", "csf", "cpf")}
    for h in horizons_days:
        sel = t_s <= h * 86400.0 + 1e-6
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows of rejected objects
            out["lon"][h] = np.degrees(np.nanmax(np.abs(lon_err[:, sel]), axis=1)) if n else np.zeros(0)
            out["rad"][h] = np.nanmax(np.abs(rad_err[:, sel]), axis=1) if n else np.zeros(0)
        out["csd"][h] = cs[:, sel].any(axis=1)
        out["cpd"][h] = cp[:, sel].any(axis=1)
        out["csf"][h] = cs[:, sel].mean(axis=1) if n else np.zeros(0)
        out["cpf"][h] = cp[:, sel].mean(axis=1) if n else np.zeros(0)
    return ProjectionError(
        ids=np.asarray(ids if ids is not None else [s.satnum for s in satrecs], dtype=np.int64),
        names=list(names) if names is not None else [""] * n, inclination_deg=np.degrees(inc), ok=ok,
        horizons_days=tuple(horizons_days), lon_err_deg=out["lon"], radius_err_km=out["rad"],
        cell_sphere_differs=out["csd"], cell_plane_differs=out["cpd"], cell_sphere_fraction=out["csf"],
        cell_plane_fraction=out["cpf"], step_s=step_s,
    )
