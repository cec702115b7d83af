"""The track table: every track of every sensor as one set of arrays (docs/tracking.md).

A track belongs to one sensor (``sensor``, a row of the run's sensor table), as a belief
map does; its state is planar inertial ``x`` = [x, y, vx, vy] (km, km/s) with covariance
``P`` (4, 4), valid at the time of the last predict, and ``x_u``, ``P_u`` the same at
``t_u``, its last update (or start): a track is predicted from there, in one unscented
transform over the whole time since, not step by step (docs/tracking.md, "The filter").
Status (as recorded):
``TENTATIVE`` (0) until ``confirm_hits`` associated updates, then ``CONFIRMED`` (1);
``LOST`` (2) in the step it is dropped (missed ``miss_limit`` looks in a row, or its
position no longer known to within the tolerance, Figure 6.5's dashed arrows, or its
estimate :func:`escaped`).

Rows are kept in creation order (track ids increase), so that every selection below is
deterministic; removing rows keeps that order.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from orbits.elements import inverse_semi_major_axis

TENTATIVE, CONFIRMED, LOST = 0, 1, 2
STATUS_NAMES = {TENTATIVE: "tentative", CONFIRMED: "confirmed", LOST: "lost"}


@dataclass
class TrackTable:
    """T tracks as arrays; build an empty one with :meth:`empty`."""

    ids: np.ndarray  # (T,) int64, unique in a run, increasing
    sensor: np.ndarray  # (T,) int64 row of the owning sensor
    status: np.ndarray  # (T,) uint8 TENTATIVE | CONFIRMED | LOST
    x: np.ndarray  # (T, 4) inertial state [km, km/s]
    P: np.ndarray  # (T, 4, 4) covariance
    hits: np.ndarray  # (T,) int64 associated updates since the start
    misses: np.ndarray  # (T,) int64 looks in a row without an associated measurement
    object_id: np.ndarray  # (T,) int64 true object of the last associated measurement (-1 none); evaluation only
    cell: np.ndarray  # (T,) int64 predicted cell at the last predict (-1 outside the domain)
    born_s: np.ndarray  # (T,) float64 time the track was started [s]
    holds: np.ndarray  # (T,) bool: its cell's belief map row is its object's (it carries it on a move)
    belief: np.ndarray  # (T, K) float64 log belief it took along while it could not say its cell
    x_u: np.ndarray  # (T, 4) state at the last update (or start)
    P_u: np.ndarray  # (T, 4, 4) its covariance
    t_u: np.ndarray  # (T,) float64 time of the last update (or start) [s]

    @classmethod
    def empty(cls) -> "TrackTable":
        return cls(ids=np.empty(0, np.int64), sensor=np.empty(0, np.int64), status=np.empty(0, np.uint8),
                   x=np.empty((0, 4)), P=np.empty((0, 4, 4)), hits=np.empty(0, np.int64),
                   misses=np.empty(0, np.int64), object_id=np.empty(0, np.int64), cell=np.empty(0, np.int64),
                   born_s=np.empty(0), holds=np.empty(0, bool), belief=np.empty((0, 3)), x_u=np.empty((0, 4)),
                   P_u=np.empty((0, 4, 4)), t_u=np.empty(0))

    def __len__(self) -> int:
        return len(self.ids)

    def select(self, keep: np.ndarray) -> "TrackTable":
        """The rows where ``keep`` (T,) bool is True (or the given row indices), order kept."""
        return TrackTable(**{f.name: getattr(self, f.name)[keep] for f in fields(self)})

    def append(self, other: "TrackTable") -> "TrackTable":
        """This table's rows, then ``other``'s."""
        return TrackTable(**{f.name: np.concatenate([getattr(self, f.name), getattr(other, f.name)])
                             for f in fields(self)})

    @classmethod
    def new(cls, first_id: int, sensor: np.ndarray, x: np.ndarray, P: np.ndarray, object_id: np.ndarray,
            cell: np.ndarray, t: float) -> "TrackTable":
        """M tentative tracks with ids first_id, first_id + 1, ... and one hit each, each
        holding its cell (started where its sensor decided an object is)."""
        m = len(sensor)
        return cls(ids=np.arange(first_id, first_id + m, dtype=np.int64), sensor=sensor.astype(np.int64),
                   status=np.full(m, TENTATIVE, np.uint8), x=x, P=P, hits=np.ones(m, np.int64),
                   misses=np.zeros(m, np.int64), object_id=object_id.astype(np.int64),
                   cell=cell.astype(np.int64), born_s=np.full(m, float(t)), holds=np.ones(m, bool),
                   belief=np.zeros((m, 3)), x_u=np.array(x, dtype=np.float64), P_u=np.array(P, dtype=np.float64),
                   t_u=np.full(m, float(t)))

    def anchor(self, rows: np.ndarray, t: float) -> None:
        """Make the current x, P of ``rows`` (indices or a (T,) mask) the state predictions
        start from, at time t [s] (after an update)."""
        self.x_u[rows] = self.x[rows]
        self.P_u[rows] = self.P[rows]
        self.t_u[rows] = float(t)


def confirm(status: np.ndarray, hits: np.ndarray, confirm_hits: int, localised: np.ndarray | None = None) -> np.ndarray:
    """Status (T,) after the M-hits rule: a tentative track with ``hits >= confirm_hits`` (and,
    where ``localised`` (T,) bool is given, whose position is known to within its tolerance)
    is confirmed."""
    out = status.copy()
    ok = (status == TENTATIVE) & (hits >= confirm_hits)
    if localised is not None:
        ok &= localised
    out[ok] = CONFIRMED
    return out


def cell_moves(sensor: np.ndarray, old_cell: np.ndarray, new_cell: np.ndarray, n_cells: int):
    """Which belief cells a confirmed track's move empties and fills, per sensor map.

    ``sensor``, ``old_cell``, ``new_cell`` (T,) for the confirmed tracks (cells -1 outside).
    Returns ``(src, dst, vacated)`` as flat rows ``sensor * n_cells + cell``: ``src`` (M,)
    -> ``dst`` (M,) for every track that changed cell inside the domain (the destination
    takes the source's belief), and ``vacated`` (V,) the cells left with no confirmed
    track of the same sensor predicted in them (they fall back to the prior). A track
    leaving the domain only vacates; one entering it has no belief to carry and moves
    nothing. Sorted, unique vacated rows.
    """
    moved = (old_cell != new_cell) & (old_cell >= 0)
    carried = moved & (new_cell >= 0)
    src = sensor[carried] * n_cells + old_cell[carried]
    dst = sensor[carried] * n_cells + new_cell[carried]
    still = sensor[new_cell >= 0] * n_cells + new_cell[new_cell >= 0]
    left = np.unique(sensor[moved] * n_cells + old_cell[moved])
    vacated = left[~np.isin(left, still)]
    return src, dst, vacated


def escaped(x: np.ndarray, P: np.ndarray, r_max: float, mu: float) -> np.ndarray:
    """(T,) bool: estimates x (T, 4) [km, km/s], P (T, 4, 4) that no longer describe an Earth
    orbit a domain of outer radius ``r_max`` [km] can hold: an open orbit (vis-viva
    1 / a = 2 / r - v^2 / mu <= 0, mu [km^3/s^2]; every object of the domain is bound), a
    position spread sqrt(trace P_pos) beyond ``r_max``, or a non-finite or non-positive
    position block."""
    x = np.asarray(x, dtype=np.float64)
    P = np.asarray(P, dtype=np.float64)
    inv_a = inverse_semi_major_axis(x[:, :2], x[:, 2:], mu)
    with np.errstate(invalid="ignore", over="ignore"):
        p00, p11, p01 = P[:, 0, 0], P[:, 1, 1], P[:, 0, 1]
        ok = (np.isfinite(x).all(axis=1) & np.isfinite(P).all(axis=(1, 2)) & (inv_a > 0.0)
              & (p00 > 0.0) & (p11 > 0.0) & (p00 * p11 - p01 * p01 > 0.0) & (p00 + p11 <= r_max ** 2))
    return ~ok
