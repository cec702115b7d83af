"""ssa.track.tracks.escaped: which estimates no longer describe an Earth orbit of the domain."""

from __future__ import annotations

import math

import numpy as np

from orbits.constants import MU_EARTH
from ssa.track.tracks import escaped

R_MAX = 44_164.0


def _circular(r):
    v = math.sqrt(MU_EARTH / r)
    return np.array([r, 0.0, 0.0, v])


def test_bound_orbits_with_modest_covariances_have_not_escaped():
    x = np.array([_circular(r) for r in (6_700.0, 26_560.0, 42_164.0)])
    x[1, 3] *= 1.4  # an eccentric but bound orbit (below sqrt(2) x circular speed)
    P = np.tile(np.diag([1e4, 1e4, 1e-2, 1e-2]), (3, 1, 1))
    assert escaped(x, P, R_MAX, MU_EARTH).tolist() == [False, False, False]


def test_each_condition_alone_makes_an_estimate_escaped():
    base = _circular(7_000.0)
    good = np.diag([1e2, 1e2, 1e-4, 1e-4])
    cases = []
    x = base.copy(); x[3] *= math.sqrt(2.0) * 1.0001; cases.append((x, good))  # just above escape speed
    x = base.copy(); x[3] *= math.sqrt(2.0); cases.append((x, good))  # exactly parabolic: 1 / a = 0 (to rounding)
    P = good.copy(); P[0, 0] = P[1, 1] = 0.5 * R_MAX**2 * 1.001; cases.append((base, P))  # spread just beyond r_max
    P = good.copy(); P[0, 1] = P[1, 0] = 2e2; cases.append((base, P))  # position block not positive definite
    P = good.copy(); P[2, 2] = np.inf; cases.append((base, P))  # not finite
    x = base.copy(); x[0] = np.nan; cases.append((x, good))
    xs = np.array([c[0] for c in cases])
    Ps = np.array([c[1] for c in cases])
    out = escaped(xs, Ps, R_MAX, MU_EARTH)
    assert out[[0, 2, 3, 4, 5]].all()
    # the parabolic case sits on the boundary: escaped unless rounding leaves 1 / a a hair above 0
    inv_a = 2.0 / 7_000.0 - (xs[1, 3] ** 2) / MU_EARTH
    assert out[1] == (not inv_a > 0.0)
    P = good.copy(); P[0, 0] = P[1, 1] = 0.5 * R_MAX**2 * 0.999
    assert not escaped(base[None], P[None], R_MAX, MU_EARTH)[0]  # just inside: still an estimate
