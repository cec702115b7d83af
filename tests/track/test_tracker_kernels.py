"""The tracker's small kernels, against direct computations: measurement positions,
custody and errors of labelled tracks, and the cells a lost track's object may be in."""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from orbits.constants import MU_EARTH
from orbits.earth import inertial_to_fixed
from ssa.core.grid import PolarGrid
from ssa.track.consistency import CUSTODY_D2, track_errors
from ssa.track.measurement import measurement_positions, range_bearing
from ssa.track.occupancy import search_region
from ssa.track.ukf import UKFParams


def test_a_noiseless_range_bearing_measurement_is_placed_on_its_object():
    rng = np.random.default_rng(3)
    sensor = rng.uniform(-7000, 7000, (50, 2))
    obj = rng.uniform(-40000, 40000, (50, 2))
    z = range_bearing(obj, sensor)
    pos, spread = measurement_positions(z, sensor, np.zeros((50, 2)), np.full(50, 0.05), np.full(50, 5e-4),
                                        np.full(50, 1818.0), np.full(50, 1400.0))
    np.testing.assert_allclose(pos, obj, atol=1e-6)
    np.testing.assert_allclose(spread, 3 * 0.05 + 3 * 5e-4 * z[:, 0])


def test_an_angles_only_measurement_is_placed_where_its_ray_passes_closest_to_the_cell_centroid():
    rng = np.random.default_rng(4)
    sensor = rng.uniform(-7000, 7000, (40, 2))
    centroid = sensor + rng.uniform(5000, 30000, (40, 1)) * np.stack([np.ones(40), rng.uniform(-0.3, 0.3, 40)], 1)
    bearing = np.arctan2(*(centroid - sensor)[:, ::-1].T) + rng.uniform(-0.05, 0.05, 40)
    z = np.stack([np.full(40, np.nan), bearing], axis=1)
    pos, spread = measurement_positions(z, sensor, centroid, np.full(40, np.inf), np.full(40, 1e-5),
                                        np.full(40, 100.0), np.full(40, 50.0))
    u = np.stack([np.cos(bearing), np.sin(bearing)], axis=1)
    # brute force: the point of the ray closest to the centroid, over a fine grid of ranges
    ranges = np.linspace(1.0, 60000.0, 600001)
    for i in range(0, 40, 8):
        pts = sensor[i] + ranges[:, None] * u[i]
        best = pts[np.argmin(np.hypot(*(pts - centroid[i]).T))]
        np.testing.assert_allclose(pos[i], best, atol=0.2)
    np.testing.assert_allclose(spread, 150.0)


def test_custody_is_the_three_sigma_ellipse_and_unlabelled_tracks_have_no_error():
    rng = np.random.default_rng(5)
    T = 400
    A = rng.normal(size=(T, 2, 2)) * 30
    Pp = A @ np.swapaxes(A, 1, 2) + np.eye(2)
    P = np.zeros((T, 4, 4))
    P[:, :2, :2] = Pp
    P[:, 2:, 2:] = np.eye(2)
    obj = rng.uniform(-9000, 9000, (T, 2))
    e = np.einsum("tij,tj->ti", np.linalg.cholesky(Pp), rng.normal(size=(T, 2)) * 2.2)
    x = np.zeros((T, 4))
    x[:, :2] = obj + e
    labelled = rng.uniform(size=T) < 0.8
    idx = np.flatnonzero(labelled)
    sq, custody = track_errors(x, P, labelled, idx, obj)  # object row i for track i
    assert np.isnan(sq[~labelled]).all()
    np.testing.assert_allclose(sq[labelled], (e[labelled] ** 2).sum(axis=1))
    d2 = np.array([e[i] @ np.linalg.inv(Pp[i]) @ e[i] for i in range(T)])
    np.testing.assert_array_equal(custody, labelled & (d2 <= chi2.ppf(0.9973, 2)))
    assert 0 < custody.sum() < labelled.sum()  # both sides of the ellipse occur
    assert CUSTODY_D2 == chi2.ppf(0.9973, 2)


def test_the_search_region_holds_the_cell_of_the_predicted_estimate_and_is_per_sensor():
    grid = PolarGrid.uniform(24, 36)
    N = grid.n_cells
    r, v = 7000.0, np.sqrt(MU_EARTH / 7000.0)
    x = np.array([[r, 0.0, 0.0, v], [0.0, 26000.0, -np.sqrt(MU_EARTH / 26000.0), 0.0]])
    P = np.stack([np.diag([1.0, 1.0, 1e-6, 1e-6]), np.diag([4e6, 1e4, 1e-2, 1e-2])])
    rows = search_region(x, P, np.array([0, 2]), grid, N, 0.3, 60.0, UKFParams(q=1e-12))
    assert np.all(np.diff(rows) > 0)
    s0 = rows[rows < N]
    # a tight track: its predicted cell (about 60 s along its circle) alone
    ang = v * 60.0 / r
    c = grid.cell_of(inertial_to_fixed(np.array([[r * np.cos(ang), r * np.sin(ang)]]), 0.3))[0]
    np.testing.assert_array_equal(s0, [c])
    # a wide one of sensor 2: several cells, all on sensor 2's map
    s2 = rows[(rows >= 2 * N) & (rows < 3 * N)]
    assert len(s2) >= 2 and len(s2) + len(s0) == len(rows)
