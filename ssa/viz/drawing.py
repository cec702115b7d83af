"""Drawing primitives shared by the figures and the Foxglove scenes.

Pure functions of arrays (km, s, rad; positions inertial ``(..., 2)``; cells index the
Earth-fixed polar grid): the cell bounds and their wedges, entropy of a map, rotation,
two-body orbit curves, time axes, and the matplotlib primitives every map-like figure
draws (Earth disc, grid, GEO circle, fields of regard, count axes). Distances on the
figures are in thousands of km (``KM``). Nothing here touches pyplot's global state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

from orbits.constants import MU_EARTH, R_EARTH, R_GEO
from ssa.viz.palette import EARTH_COLOUR, sensor_colour

__all__ = [
    "KM", "GRID_STYLE", "CellBounds", "map_entropy", "rotate", "orbit_ellipse", "time_axis", "state_names",
    "new_axes", "one_axes", "check_series", "draw_earth", "draw_grid", "draw_geo", "draw_fields_of_regard",
    "set_square_extent", "count_axis", "legend_outside", "covariance_ellipse",
]

#: plots show distances in thousands of km
KM = 1000.0
#: the polar grid's lines
GRID_STYLE = dict(facecolor="none", edgecolor="0.55", linewidth=0.6)


def state_names(n_states: int) -> list[str]:
    """Names of the K cell states: ['empty', 'F', 'G'] (K = 3) or ['empty', 'object'] (K = 2)."""
    if n_states == 3:
        return ["empty", "F", "G"]
    if n_states == 2:
        return ["empty", "object"]
    raise ValueError(f"n_states: {n_states!r}; expected 2 or 3")


def time_axis(t_s) -> tuple[np.ndarray, str]:
    """Times [s] on a readable axis: (values in hours, 'time [h]') up to 72 h, else days."""
    t = np.asarray(t_s, dtype=float)
    span = float(np.nanmax(np.abs(t))) if t.size else 0.0
    if span <= 72 * 3600.0:
        return t / 3600.0, "time [h]"
    return t / 86400.0, "time [days]"



def new_axes(fig_or_ax, shape: tuple[int, int], figsize, name: str = "ax", *, sharey: bool = False):
    """A (rows, cols) array of Axes: new ones (x shared) on a new Figure, or the ones given."""
    if fig_or_ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        axes = np.asarray(fig.subplots(*shape, squeeze=False, sharex=True, sharey=sharey))
        return fig, axes
    axes = np.asarray(fig_or_ax, dtype=object).reshape(-1)
    if axes.size != shape[0] * shape[1]:
        raise ValueError(f"{name}: {axes.size} Axes given; expected {shape[0] * shape[1]} "
                         f"(a {shape[0]} x {shape[1]} layout)")
    return axes[0].figure, axes.reshape(shape)


def one_axes(ax, figsize):
    """One Axes: a new one on a new Figure, or the one given (with its Figure)."""
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.add_subplot()
    return ax.figure, ax


@dataclass(frozen=True)
class CellBounds:
    """Earth-fixed bounds of the N cells: radii [km] and polar angles [rad], each (N,)."""

    r_inner: np.ndarray
    r_outer: np.ndarray
    theta_start: np.ndarray
    theta_end: np.ndarray

    def __post_init__(self):
        arrays = {}
        for name in ("r_inner", "r_outer", "theta_start", "theta_end"):
            a = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: non-finite cell bounds; expected finite km / rad")
            arrays[name] = a
            object.__setattr__(self, name, a)
        n = arrays["r_inner"].size
        for name, a in arrays.items():
            if a.size != n:
                raise ValueError(f"{name}: {a.size} cells; expected {n} like r_inner")
        if np.any(arrays["r_outer"] <= arrays["r_inner"]) or np.any(arrays["r_inner"] < 0):
            raise ValueError("r_outer: every cell needs 0 <= r_inner < r_outer [km]")

    @classmethod
    def from_recording(cls, rec) -> CellBounds:
        return cls(rec.r_inner_km, rec.r_outer_km, rec.theta_start_rad, rec.theta_end_rad)

    @property
    def n_cells(self) -> int:
        return int(self.r_inner.size)

    def sweep(self) -> np.ndarray:
        """(N,) angular width of each cell [rad], in (0, 2 pi] (an end below the start wraps)."""
        w = np.mod(self.theta_end - self.theta_start, 2.0 * math.pi)
        return np.where(w <= 0.0, 2.0 * math.pi, w)

    def midpoints(self) -> np.ndarray:
        """(N, 2) Earth-fixed points at mid-radius on each cell's bisector [km]."""
        r = 0.5 * (self.r_inner + self.r_outer)
        th = self.theta_start + 0.5 * self.sweep()
        return np.stack([r * np.cos(th), r * np.sin(th)], axis=-1)

    def wedges(self, cells=None, rotation: float = 0.0, scale: float = 1.0) -> list[Wedge]:
        """Annular-sector patches for ``cells`` (default all), rotated by ``rotation`` [rad], lengths / scale."""
        idx = np.arange(self.n_cells) if cells is None else np.asarray(cells, dtype=np.int64).reshape(-1)
        t1 = np.degrees(self.theta_start[idx] + rotation)
        t2 = t1 + np.degrees(self.sweep()[idx])
        ro, ri = self.r_outer[idx] / scale, self.r_inner[idx] / scale
        return [Wedge((0.0, 0.0), o, a, b, width=o - i) for o, i, a, b in zip(ro, ri, t1, t2)]

    def check_cells(self, cells, name: str = "cells") -> np.ndarray:
        c = np.asarray(cells, dtype=np.int64).reshape(-1)
        if c.size and (c.min() < 0 or c.max() >= self.n_cells):
            bad = c[(c < 0) | (c >= self.n_cells)][0]
            raise ValueError(f"{name}: cell {int(bad)} is outside 0..{self.n_cells - 1}")
        return c


def map_entropy(p) -> np.ndarray:
    """Entropy [nats] of each row of probabilities (N, K) -> (N,), with 0 ln 0 = 0 (``ssa.core.belief.entropy``)."""
    from ssa.core.belief import entropy

    p = np.asarray(p, dtype=float)
    with np.errstate(divide="ignore"):  # ln 0 = -inf: a zero term, as entropy() treats it
        return entropy(np.log(p))


def rotate(r: np.ndarray, angle) -> np.ndarray:
    """Rotate (..., 2) vectors counter-clockwise by ``angle`` [rad] (broadcast over leading axes)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = r[..., 0], r[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def orbit_ellipse(r, v, n: int = 361, mu: float = MU_EARTH) -> np.ndarray:
    """Two-body orbit through inertial states r (M, 2) [km], v (M, 2) [km/s] -> (M, n, 2) [km].

    Samples the conic at n true anomalies over one revolution (closed: the last point
    equals the first). Unbound states (e >= 1) give NaN rows.
    """
    r = np.atleast_2d(np.asarray(r, dtype=float))
    v = np.atleast_2d(np.asarray(v, dtype=float))
    if r.shape[-1] != 2 or v.shape != r.shape:
        raise ValueError(f"r, v: shapes {r.shape} and {v.shape}; expected equal (M, 2)")
    rn = np.linalg.norm(r, axis=-1)
    h = r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]
    ev = ((np.sum(v * v, axis=-1) - mu / rn)[:, None] * r - np.sum(r * v, axis=-1)[:, None] * v) / mu
    e = np.linalg.norm(ev, axis=-1)
    omega = np.arctan2(ev[:, 1], ev[:, 0])
    p = h * h / mu
    nu = np.linspace(0.0, 2.0 * math.pi, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        rad = p[:, None] / (1.0 + e[:, None] * np.cos(nu[None, :]))
    rad[e >= 1.0] = np.nan
    ang = omega[:, None] + nu[None, :]  # sense of motion does not matter for the curve
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)



def covariance_ellipse(center, covariance, n_sigma: float = 3.0, n: int = 73) -> np.ndarray:
    """The ``n_sigma`` ellipses {c + L u : |u| = n_sigma} of 2-D covariances -> (M, n, 2) (closed).

    center (M, 2) [km]; covariance (M, 2, 2) [km^2] (symmetrised; negative eigenvalues, from
    round-off, count as 0). The points are on the Mahalanobis distance ``n_sigma`` contour.
    """
    c = np.atleast_2d(np.asarray(center, dtype=float))
    P = np.asarray(covariance, dtype=float).reshape(-1, 2, 2)
    if c.shape[-1] != 2 or P.shape[0] != c.shape[0]:
        raise ValueError(f"covariance: shape {P.shape} for centres {c.shape}; expected (M, 2, 2) and (M, 2)")
    w, V = np.linalg.eigh(0.5 * (P + np.swapaxes(P, 1, 2)))
    a = np.linspace(0.0, 2.0 * math.pi, n)
    u = np.stack([np.cos(a), np.sin(a)], axis=-1)  # (n, 2)
    half = V * np.sqrt(np.maximum(w, 0.0))[:, None, :]  # (M, 2, 2): columns scaled by the sigmas
    return c[:, None, :] + n_sigma * np.einsum("mij,nj->mni", half, u)


def check_series(t, arrays: dict, labels) -> tuple[int, int]:
    """(T, S) of time series ``arrays`` (name -> (T, S)) over t (T,) with S labels; ValueError naming the array."""
    T = t.size
    S = len(labels)
    for name, a in arrays.items():
        if a.shape != (T, S):
            raise ValueError(f"{name}: shape {a.shape}; expected (T, S) = ({T}, {S})")
    return T, S


def draw_earth(ax, meridian_rad: float | None = None) -> None:
    """The Earth's disc (gid 'earth'), and a white prime-meridian mark at ``meridian_rad`` if given."""
    ax.add_patch(Circle((0, 0), R_EARTH / KM, facecolor=EARTH_COLOUR, edgecolor="none", alpha=0.85,
                        gid="earth", zorder=1, label="Earth"))
    if meridian_rad is not None:
        ax.plot([0, R_EARTH / KM * math.cos(meridian_rad)], [0, R_EARTH / KM * math.sin(meridian_rad)],
                color="white", lw=1.0, zorder=2, gid="meridian", label="prime meridian")


def draw_grid(ax, bounds: CellBounds, rotation: float = 0.0, **style) -> PatchCollection:
    """The polar grid's cells as outlines (gid 'grid'), turned by ``rotation`` [rad]; ``style`` overrides GRID_STYLE."""
    grid = PatchCollection(bounds.wedges(rotation=rotation, scale=KM), gid="grid", zorder=2,
                           **{**GRID_STYLE, **style})
    ax.add_collection(grid)
    return grid


def draw_geo(ax) -> None:
    """The geostationary radius as a dashed circle (gid 'geo')."""
    ax.add_patch(Circle((0, 0), R_GEO / KM, facecolor="none", edgecolor=EARTH_COLOUR, lw=1.4, ls="--",
                        gid="geo", zorder=3, label="GEO"))


def draw_fields_of_regard(ax, bounds: CellBounds, sensor_ids, fields_of_regard, rotation: float = 0.0) -> None:
    """Each sensor's field of regard (its cells) shaded in its colour (gid 'for:<id>')."""
    for i, (sid, cells) in enumerate(zip(sensor_ids, fields_of_regard)):
        if len(cells):
            ax.add_collection(PatchCollection(bounds.wedges(cells, rotation=rotation, scale=KM), gid=f"for:{sid}",
                                              facecolor=sensor_colour(i), edgecolor="none", alpha=0.28,
                                              zorder=1.5, label=f"field of regard V{sid}"))


def set_square_extent(ax, radius_km: float, frame: str) -> None:
    """Equal axes from -radius to +radius (5 % margin), labelled in 1000 km of the named frame."""
    extent = radius_km / KM * 1.05
    ax.set_aspect("equal")
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_xlabel(f"x ({frame}) [1000 km]")
    ax.set_ylabel(f"y ({frame}) [1000 km]")


def count_axis(ax, peak: float) -> None:
    """A y axis of counts: from 0 to a little above ``peak`` (at least 0..1), integer ticks."""
    peak = float(peak) if np.isfinite(peak) else 0.0
    ax.set_ylim(0, max(1.0, peak) * 1.08)
    ax.yaxis.get_major_locator().set_params(integer=True)


def legend_outside(ax_or_fig, **kw):
    """A frameless legend to the right of an Axes (or of a Figure's Axes)."""
    return ax_or_fig.legend(**{"fontsize": 8, "loc": "upper left", "bbox_to_anchor": (1.01, 1.0),
                               "frameon": False, **kw})


def label_bottom(ax, k: int, n: int, nrows: int, xlabel: str) -> None:
    """Panel k of n small multiples laid out column-major in ``nrows`` rows: the time axis
    label and tick labels on the last panel of each column."""
    if k % nrows == nrows - 1 or k == n - 1:
        ax.set_xlabel(xlabel)
        ax.xaxis.set_tick_params(labelbottom=True)


def hide_unused(axes, n: int, nrows: int, ncols: int) -> None:
    """Hide the panels after the n used ones of a column-major (nrows, ncols) grid."""
    for k in range(n, nrows * ncols):
        axes[k % nrows, k // nrows].set_visible(False)
