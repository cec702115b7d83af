"""What a confirmed track tells the map (ssa.track.occupancy), against independent
references: the grid's own cell lookup for the disc inside a cell, the exact Rayleigh
tail and Monte Carlo for the Gaussian bound, and the defining properties of the bounded
belief (hypothesis)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssa.core.grid import PolarGrid
from ssa.track.occupancy import bound_empty, inner_distance, outside_cell_bound


def _grids():
    return [PolarGrid.uniform(6, 12), PolarGrid([6378.0, 7000.0, 9000.0, 20000.0, 45000.0], 7, theta_start=0.4),
            PolarGrid.uniform(3, 2, theta_start=-1.0), PolarGrid.uniform(4, 1)]


@pytest.mark.parametrize("grid", _grids(), ids=lambda g: f"{g.n_rings}x{g.n_sectors}")
def test_the_disc_of_the_inner_distance_lies_inside_the_cell(grid):
    """Every point of the disc of radius ``inner_distance`` (shrunk by 1e-9 relative) around a
    point falls in the point's own cell by the grid's lookup (``cell_of``): 2,000 random
    points, 64 rim points each."""
    rng = np.random.default_rng(7)
    n = 2000
    r = rng.uniform(grid.r_min, grid.r_max, n)
    th = rng.uniform(-np.pi, np.pi, n)
    p = np.column_stack([r * np.cos(th), r * np.sin(th)])
    c = grid.cell_of(p)
    ok = c >= 0
    p, c, r, th = p[ok], c[ok], r[ok], th[ok]
    d = inner_distance(r, th, grid.r_inner[c], grid.r_outer[c], grid.theta_start[c], grid.theta_end[c],
                       grid.n_sectors)
    assert np.all(d >= 0) and np.all(np.isfinite(d))
    phi = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    rim = p[:, None, :] + (d * (1 - 1e-9))[:, None, None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)[None]
    assert np.array_equal(grid.cell_of(rim), np.broadcast_to(c[:, None], rim.shape[:2]))


def test_the_inner_distance_is_the_radial_gap_when_the_sector_sides_are_far():
    grid = PolarGrid.uniform(4, 1)  # one sector: no sector sides
    r = np.array([7000.0, 20000.0])
    c = grid.cell_of(np.column_stack([r, np.zeros(2)]))
    d = inner_distance(r, np.zeros(2), grid.r_inner[c], grid.r_outer[c], grid.theta_start[c], grid.theta_end[c], 1)
    np.testing.assert_allclose(d, np.minimum(r - grid.r_inner[c], grid.r_outer[c] - r))


def test_the_bound_is_the_rayleigh_tail_for_a_circular_covariance_and_above_monte_carlo_otherwise():
    d = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    s2 = 1.7
    P = np.broadcast_to(s2 * np.eye(2), (5, 2, 2)).copy()
    np.testing.assert_allclose(outside_cell_bound(d, P), np.exp(-d ** 2 / (2 * s2)), rtol=1e-14)
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=(2, 2))
        cov = a @ a.T + 0.05 * np.eye(2)
        e = rng.multivariate_normal(np.zeros(2), cov, 200_000)
        r = np.hypot(e[:, 0], e[:, 1])
        dd = np.quantile(r, [0.5, 0.9, 0.99])
        mc = np.array([(r > x).mean() for x in dd])
        b = outside_cell_bound(dd, np.broadcast_to(cov, (3, 2, 2)).copy())
        assert np.all(b >= mc - 4 * np.sqrt(mc * (1 - mc) / len(r)))


beliefs = st.lists(st.floats(1e-6, 1.0), min_size=3, max_size=3)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(beliefs, st.floats(1e-12, 1.0)), min_size=1, max_size=8))
def test_bounded_belief_properties(rows):
    p = np.array([r for r, _ in rows])
    p /= p.sum(axis=1, keepdims=True)
    cap = np.array([c for _, c in rows])
    lp = np.log(p)
    lout = bound_empty(lp, cap)
    out = np.exp(lout)
    np.testing.assert_allclose(out.sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(out[:, 0] <= cap * (1 + 1e-12))
    under = p[:, 0] <= cap
    np.testing.assert_array_equal(lout[under], lp[under])  # rows within their bound are untouched
    over = ~under
    np.testing.assert_allclose(out[over, 0], cap[over], rtol=1e-12)
    np.testing.assert_allclose(out[over, 1] / out[over, 2], p[over, 1] / p[over, 2], rtol=1e-9)  # ratios kept
    again = np.exp(bound_empty(np.log(out), cap))
    np.testing.assert_allclose(again, out, rtol=1e-12)  # applying the same bound twice changes nothing more


def test_a_belief_certain_of_empty_shares_the_rest_equally():
    with np.errstate(divide="ignore"):
        lp = np.log(np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(np.exp(bound_empty(lp, np.array([0.1]))), [[0.1, 0.45, 0.45]])
