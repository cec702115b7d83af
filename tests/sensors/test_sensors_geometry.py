"""Geometry kernels: look angle, line of sight, field of regard, link graph.

References are hand-worked configurations and a pure-Python scalar brute force (acos of
the normalised dot product; occlusion from the roots of |a + t (b - a)| = R), never the
kernels themselves.
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from orbits.constants import R_EARTH, R_GEO
from sensors import geometry
from sensors.geometry import (
    cells_in_field_of_regard,
    field_of_regard_csr,
    in_field_of_regard,
    in_field_of_regard_reference,
    line_of_sight,
    link_graph,
    look_angle,
)

DEG = math.pi / 180.0


def polar(r, theta):
    return np.array([r * math.cos(theta), r * math.sin(theta)])


# ----------------------------------------------------------------------------- brute force


def brute_look_angle(s, p):
    dx, dy = p[0] - s[0], p[1] - s[1]
    rho = math.hypot(dx, dy)
    if rho == 0.0:
        return 0.0
    c = (s[0] * dx + s[1] * dy) / (math.hypot(s[0], s[1]) * rho)
    return math.acos(max(-1.0, min(1.0, c)))


def brute_blocked(a, b, radius):
    """Segment a-b meets the open disc |p| < radius: roots of |a + t d|^2 = radius^2."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    qa = dx * dx + dy * dy
    qb = 2.0 * (a[0] * dx + a[1] * dy)
    qc = a[0] ** 2 + a[1] ** 2 - radius * radius
    if qa == 0.0:
        return qc < 0.0
    disc = qb * qb - 4.0 * qa * qc
    if disc <= 0.0:
        return False  # line misses or grazes the disc
    t1 = (-qb - math.sqrt(disc)) / (2.0 * qa)
    t2 = (-qb + math.sqrt(disc)) / (2.0 * qa)
    return t1 < 1.0 and t2 > 0.0


def segment_clearance(a, b):
    """Smallest |p| over the segment (to keep random cases away from the boundary)."""
    d = np.subtract(b, a)
    dd = float(d @ d)
    t = 0.0 if dd == 0.0 else min(1.0, max(0.0, -float(np.dot(a, d)) / dd))
    return float(np.hypot(*(np.asarray(a) + t * d)))


def brute_in_for(s, p, max_range, half_angle, radius):
    if math.hypot(p[0] - s[0], p[1] - s[1]) > max_range:
        return False
    if brute_look_angle(s, p) > half_angle:
        return False
    return radius is None or not brute_blocked(s, p, radius)


# ----------------------------------------------------------------------------- look angle


def test_look_angle_hand_cases(fp_raise):
    s = polar(R_EARTH, 0.0)
    targets = np.array([
        [R_EARTH + 1000.0, 0.0],      # zenith
        [R_EARTH, 1000.0],            # horizon
        [R_EARTH - 1000.0, 0.0],      # nadir
        [R_EARTH + 1000.0, 1000.0],   # 45 deg
        [R_EARTH, 0.0],               # the sensor itself
    ])
    np.testing.assert_allclose(look_angle(s, targets), [0.0, math.pi / 2, math.pi, math.pi / 4, 0.0],
                               atol=1e-15)


def test_look_angle_is_not_the_printed_formula():
    # (5.21) as printed gives pi for an object straight overhead; docs/sensors.md (look angle).
    s = polar(R_EARTH, 1.0)
    assert look_angle(s, polar(R_GEO, 1.0)) == pytest.approx(0.0, abs=1e-12)


def test_look_angle_sensor_at_origin_is_nan():
    assert np.isnan(look_angle([0.0, 0.0], [1.0, 2.0]))


def test_look_angle_broadcasts():
    rng = np.random.default_rng(3)
    s = rng.normal(size=(3, 1, 2)) * 7000
    t = rng.normal(size=(4, 2)) * 7000
    psi = look_angle(s, t)
    assert psi.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert psi[i, j] == pytest.approx(brute_look_angle(s[i, 0], t[j]), abs=1e-7)


@settings(max_examples=150, deadline=None)
@given(r_s=st.floats(R_EARTH, 60000), th_s=st.floats(-10, 10),
       r_t=st.floats(0, 60000), th_t=st.floats(-10, 10), rot=st.floats(-10, 10))
def test_look_angle_matches_acos_and_is_rotation_invariant(r_s, th_s, r_t, th_t, rot):
    s, t = polar(r_s, th_s), polar(r_t, th_t)
    assume(np.hypot(*(t - s)) > 1e-3)
    psi = float(look_angle(s, t))
    assert 0.0 <= psi <= math.pi
    assert psi == pytest.approx(brute_look_angle(s, t), abs=2e-7)
    c, sn = math.cos(rot), math.sin(rot)
    rmat = np.array([[c, -sn], [sn, c]])
    assert float(look_angle(rmat @ s, rmat @ t)) == pytest.approx(psi, abs=1e-9)


# ----------------------------------------------------------------------------- line of sight


def test_line_of_sight_hand_cases(fp_raise):
    leo = R_EARTH + 500.0
    assert not line_of_sight(polar(leo, 0.0), polar(leo, math.pi))          # through the Earth
    assert line_of_sight(polar(leo, 0.0), polar(leo, 0.3))                  # same side
    x = 5000.0
    assert line_of_sight([-x, R_EARTH], [x, R_EARTH])                       # tangent: grazing ray is clear
    assert not line_of_sight([-x, R_EARTH - 1.0], [x, R_EARTH - 1.0])       # chord 1 km deep
    assert not line_of_sight([0.0, 100.0], [1e5, 0.0])                      # endpoint inside the Earth
    assert line_of_sight(polar(leo, 0.0), polar(leo, math.pi), occulting_radius=None)
    # the segment stops before the Earth: the line would cross, the segment does not
    assert line_of_sight(polar(leo, 0.0), polar(leo + 10_000.0, 0.0))


def test_ground_sensor_at_altitude_zero_sees_up_not_below_horizon(fp_raise):
    theta = np.linspace(0.0, 2 * math.pi, 2001)
    ground = np.stack([R_EARTH * np.cos(theta), R_EARTH * np.sin(theta)], axis=-1)
    up = ground * (1.0 + 1000.0 / R_EARTH)
    east = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)  # local horizontal
    vertical = ground / R_EARTH
    horizon = ground + 3000.0 * east
    dip = ground + 3000.0 * (math.cos(DEG) * east - math.sin(DEG) * vertical)  # 1 deg below
    assert line_of_sight(ground, up).all()
    assert line_of_sight(ground, horizon).all()
    assert not line_of_sight(ground, dip).any()
    assert line_of_sight(ground, ground).all()   # the sensor sees its own position


@settings(max_examples=200, deadline=None)
@given(ra=st.floats(0, 60000), ta=st.floats(-7, 7), rb=st.floats(0, 60000), tb=st.floats(-7, 7),
       radius=st.sampled_from([R_EARTH, 1.0, 20000.0]))
def test_line_of_sight_symmetric_and_matches_brute_force(ra, ta, rb, tb, radius):
    a, b = polar(ra, ta), polar(rb, tb)
    ab = bool(line_of_sight(a, b, radius))
    assert ab == bool(line_of_sight(b, a, radius))
    assume(abs(segment_clearance(a, b) - radius) > 1e-6 * radius)
    assert ab == (not brute_blocked(a, b, radius))


def test_line_of_sight_symmetric_near_tangency():
    # rays built to graze the disc, where rounding decides: the answer must not depend
    # on the order of the endpoints.
    rng = np.random.default_rng(11)
    n = 20000
    phi = rng.uniform(0, 2 * math.pi, n)
    touch = R_EARTH * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    tang = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
    a = touch - rng.uniform(1, 5e4, n)[:, None] * tang
    b = touch + rng.uniform(1, 5e4, n)[:, None] * tang
    b += rng.normal(size=(n, 2)) * 1e-6
    np.testing.assert_array_equal(line_of_sight(a, b), line_of_sight(b, a))


def test_line_of_sight_shapes():
    out = line_of_sight(np.zeros((3, 1, 2)) + [7000.0, 0.0], np.ones((4, 2)) * 8000.0)
    assert out.shape == (3, 4) and out.dtype == bool
    with pytest.raises(ValueError, match="a must have shape"):
        line_of_sight([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="occulting_radius"):
        line_of_sight([1.0, 2.0], [1.0, 2.0], occulting_radius=-1.0)


# ----------------------------------------------------------------------------- field of regard


def test_field_of_regard_hand_cases(fp_raise):
    ground = polar(R_EARTH, 0.0)
    space = polar(R_EARTH + 1000.0, 0.0)
    pts = np.array([
        [R_EARTH + 20_000.0, 0.0],             # 0: ground zenith, 20,000 km
        [R_EARTH + 60_000.0, 0.0],             # 1: ground zenith, beyond 50,000 km
        polar(R_EARTH + 1000.0, 20 * DEG),     # 2: 80 deg off the ground zenith: outside 60 deg
        [-(R_EARTH + 1000.0), 0.0],            # 3: behind the Earth from the space sensor
        [R_EARTH + 5000.0, -200.0],            # 4: near zenith of both
        [R_EARTH - 100.0, 3000.0],             # 5: below the ground horizon, clear from space
    ])
    sensors = np.stack([ground, space])
    got = in_field_of_regard(sensors, pts, [50_000.0, 20_000.0], [60 * DEG, math.pi])
    want = np.array([
        [True, False, False, False, True, False],
        [True, False, True, False, True, True],
    ])
    np.testing.assert_array_equal(got, want)
    # with occlusion off the space sensor (Psi = pi) sees behind the Earth, and below
    no_occ = in_field_of_regard(sensors, pts, [50_000.0, 20_000.0], [60 * DEG, math.pi], None)
    assert no_occ[1, 3]
    assert not no_occ[0, 5]  # the ground sensor's half angle still stops it
    # a ground sensor with Psi = 90 deg sees down to its horizon but not below
    horizon = in_field_of_regard(ground[None], np.array([[R_EARTH, 3000.0], [R_EARTH - 1.0, 3000.0]]),
                                 1e5, math.pi / 2 - 1e-12)
    np.testing.assert_array_equal(horizon, [[False, False]])
    near = in_field_of_regard(ground[None], np.array([[R_EARTH + 1.0, 3000.0], [R_EARTH - 1.0, 3000.0]]),
                              1e5, math.pi / 2)
    np.testing.assert_array_equal(near, [[True, False]])


def test_field_of_regard_full_sphere_includes_nadir_and_self():
    s = np.array([[0.0, R_EARTH + 20_000.0]])
    pts = np.array([[0.0, R_EARTH + 10_000.0], s[0], [0.0, R_EARTH + 30_000.0]])
    np.testing.assert_array_equal(in_field_of_regard(s, pts, 1e5, math.pi), [[True, True, True]])
    np.testing.assert_array_equal(in_field_of_regard(s, pts, 1e5, 0.0), [[False, True, True]])


FOR_CASES = dict(
    geometry=st.lists(st.tuples(st.floats(R_EARTH, 50_000), st.floats(-4, 4)), min_size=1, max_size=4),
    points=st.lists(st.tuples(st.floats(0, 60_000), st.floats(-4, 4)), min_size=1, max_size=25),
    ranges=st.lists(st.floats(1_000, 80_000), min_size=4, max_size=4),
    halves=st.lists(st.floats(0, math.pi), min_size=4, max_size=4),
    occlusion=st.booleans(),
)


def check_field_of_regard_against_brute_force(geometry, points, ranges, halves, occlusion):
    s = np.array([polar(r, t) for r, t in geometry])
    p = np.array([polar(r, t) for r, t in points])
    n = len(s)
    rmax, half = np.array(ranges[:n]), np.array(halves[:n])
    radius = R_EARTH if occlusion else None
    got = in_field_of_regard(s, p, rmax, half, radius)
    np.testing.assert_array_equal(got, in_field_of_regard_reference(s, p, rmax, half, radius))
    for i in range(n):
        for c in range(len(p)):
            rho = math.hypot(*(p[c] - s[i]))
            if abs(rho - rmax[i]) < 1e-6 * rmax[i] or rho < 1e-6:
                continue
            if abs(brute_look_angle(s[i], p[c]) - half[i]) < 1e-7:
                continue
            if occlusion and abs(segment_clearance(s[i], p[c]) - R_EARTH) < 1e-3:
                continue
            assert got[i, c] == brute_in_for(s[i], p[c], rmax[i], half[i], radius), (i, c)


test_field_of_regard_matches_scalar_brute_force = settings(max_examples=60, deadline=None)(
    given(**FOR_CASES)(check_field_of_regard_against_brute_force))
test_field_of_regard_matches_scalar_brute_force_sweep = pytest.mark.slow(
    settings(max_examples=3000, deadline=None)(given(**FOR_CASES)(check_field_of_regard_against_brute_force)))


@pytest.mark.parametrize("radius", [R_EARTH, None, "per-sensor"])
def test_numba_kernel_equals_numpy_reference_exactly(radius, fp_raise):
    rng = np.random.default_rng(7)
    s_n, c_n = 37, 3001
    r_s = np.where(rng.random(s_n) < 0.5, R_EARTH, rng.uniform(R_EARTH, 50_000, s_n))
    th = rng.uniform(0, 2 * math.pi, s_n)
    s = np.stack([r_s * np.cos(th), r_s * np.sin(th)], -1)
    s[0] = 0.0                       # sensor at the origin: no vertical -> all False
    p = rng.uniform(-50_000, 50_000, (c_n, 2))
    p[:5] = s[1:6]                   # points on sensors
    p[5] = np.nan                    # NaN point
    rmax = rng.uniform(1_000, 80_000, s_n)
    rmax[3] = np.inf
    half = rng.uniform(0, math.pi, s_n)
    half[4] = math.pi
    half[5] = 0.0
    occ = rng.choice([0.0, R_EARTH], s_n) if radius == "per-sensor" else radius
    fast = in_field_of_regard(s, p, rmax, half, occ)
    ref = in_field_of_regard_reference(s, p, rmax, half, occ)
    np.testing.assert_array_equal(fast, ref)
    args = geometry._prepare(s, p, rmax, half, occ)
    for parallel in (True, False):  # both thread modes, whatever the size threshold
        mask, counts = geometry._for_mask(args, parallel)
        np.testing.assert_array_equal(mask, ref)
        np.testing.assert_array_equal(counts, ref.sum(axis=1))
    assert 0.05 < fast.mean() < 0.95
    assert not fast[0].any() and not fast[:, 5].any()
    # the simulator's prepared test (limits and fixed points laid out once) gives the same masks,
    # with a sensor at the origin (the guarded unit vertical) and without (its plain division)
    for rows in (slice(None), slice(1, None)):
        o = occ[rows] if np.ndim(occ) else occ
        prepared = geometry.FieldOfRegard(len(s[rows]), rmax[rows], half[rows], o, points=p)
        np.testing.assert_array_equal(prepared(s[rows]), ref[rows])
        np.testing.assert_array_equal(geometry.FieldOfRegard(len(s[rows]), rmax[rows], half[rows], o)(s[rows], p),
                                      ref[rows])


def test_prepared_field_of_regard_checks_its_calls():
    fov = geometry.FieldOfRegard(2, 1000.0, 1.0)
    with pytest.raises(ValueError, match=r"sensor_pos must have shape \(2, 2\)"):
        fov(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="points are required"):
        fov(np.ones((2, 2)))
    with pytest.raises(ValueError, match="max_range"):
        geometry.FieldOfRegard(2, [1.0, 2.0, 3.0], 1.0)
    reach = fov(np.array([[R_EARTH, 0.0], [R_EARTH + 10.0, 0.0]]), np.array([[R_EARTH, 0.0], [R_EARTH + 10.0, 0.0]]))
    links = geometry.links_from_reach(reach)
    np.testing.assert_array_equal(links, link_graph(np.array([[R_EARTH, 0.0], [R_EARTH + 10.0, 0.0]]), 1000.0, 1.0))


def test_csr_and_index_lists_match_the_mask():
    rng = np.random.default_rng(5)
    s = rng.uniform(-40_000, 40_000, (9, 2))
    p = rng.uniform(-50_000, 50_000, (2000, 2))
    s[2] = [1e6, 0.0]  # far away: empty row
    args = (s, p, rng.uniform(5_000, 60_000, 9), rng.uniform(0, math.pi, 9))
    mask = in_field_of_regard(*args)
    indptr, indices = field_of_regard_csr(*args)
    assert indptr.dtype == np.int64 and indices.dtype == np.int64
    lists = cells_in_field_of_regard(*args)
    big = (np.repeat(s, 60, axis=0), p, np.repeat(args[2], 60), np.repeat(args[3], 60))
    assert big[0].shape[0] * p.shape[0] >= geometry.PARALLEL_MIN_PAIRS  # the threaded path
    b_ptr, b_ind = field_of_regard_csr(*big)
    b_mask = in_field_of_regard_reference(*big)
    np.testing.assert_array_equal(np.diff(b_ptr), b_mask.sum(axis=1))
    np.testing.assert_array_equal(b_ind, np.nonzero(b_mask)[1])
    assert len(lists) == 9 and lists[2].size == 0
    for i in range(9):
        np.testing.assert_array_equal(indices[indptr[i]:indptr[i + 1]], np.flatnonzero(mask[i]))
        np.testing.assert_array_equal(lists[i], np.flatnonzero(mask[i]))


def test_field_of_regard_empty_inputs_and_shape_errors():
    assert in_field_of_regard(np.zeros((0, 2)), np.ones((5, 2)), 1.0, 1.0).shape == (0, 5)
    indptr, indices = field_of_regard_csr(np.ones((3, 2)) * 7000, np.zeros((0, 2)), 1.0, 1.0)
    np.testing.assert_array_equal(indptr, [0, 0, 0, 0])
    assert indices.size == 0
    with pytest.raises(ValueError, match=r"sensor_pos must have shape \(N, 2\)"):
        in_field_of_regard(np.ones(2), np.ones((5, 2)), 1.0, 1.0)
    with pytest.raises(ValueError, match="points must have shape"):
        in_field_of_regard(np.ones((1, 2)), np.ones((5, 3)), 1.0, 1.0)
    with pytest.raises(ValueError, match=r"max_range must be a scalar or have shape \(2,\)"):
        in_field_of_regard(np.ones((2, 2)), np.ones((5, 2)), [1.0, 2.0, 3.0], 1.0)
    with pytest.raises(ValueError, match=r"occulting_radius must be None or finite and >= 0 km, got -5"):
        in_field_of_regard(np.ones((2, 2)), np.ones((5, 2)), 1.0, 1.0, -5.0)


# ----------------------------------------------------------------------------- link graph


def test_no_link_through_the_earth():
    leo = R_EARTH + 300.0
    s = np.stack([polar(leo, 0.0), polar(leo, math.pi), polar(leo, 0.5)])
    links = link_graph(s, 1e6, math.pi)
    assert not links[0, 1] and not links[1, 0]
    assert links[0, 2] and links[2, 0]
    np.testing.assert_array_equal(np.diag(links), True)
    assert link_graph(s, 1e6, math.pi, occulting_radius=None)[0, 1]


def test_link_needs_both_regions():
    s = np.stack([polar(R_EARTH, 0.0), polar(R_EARTH + 10_000.0, 0.0)])
    # sensor 0 reaches 20,000 km, sensor 1 only 5,000 km: no link
    assert not link_graph(s, [20_000.0, 5_000.0], math.pi)[0, 1]
    assert link_graph(s, [20_000.0, 15_000.0], math.pi)[0, 1]
    # sensor 1 looks only near its zenith, away from sensor 0 below it: no link
    assert not link_graph(s, 20_000.0, [math.pi / 2, math.pi / 4])[0, 1]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12))
def test_link_graph_symmetric_and_agrees_with_pairwise_rules(seed, n):
    rng = np.random.default_rng(seed)
    r = rng.uniform(R_EARTH, 50_000, n)
    th = rng.uniform(0, 2 * math.pi, n)
    s = np.stack([r * np.cos(th), r * np.sin(th)], -1)
    rng_c, half_c = rng.uniform(1e3, 8e4, n), rng.uniform(0, math.pi, n)
    links = link_graph(s, rng_c, half_c)
    np.testing.assert_array_equal(links, links.T)
    np.testing.assert_array_equal(np.diag(links), True)
    for i in range(n):
        for j in range(i + 1, n):
            rho = math.hypot(*(s[j] - s[i]))
            margins = [abs(rho - rng_c[i]), abs(rho - rng_c[j]),
                       1e3 * abs(brute_look_angle(s[i], s[j]) - half_c[i]),
                       1e3 * abs(brute_look_angle(s[j], s[i]) - half_c[j]),
                       abs(segment_clearance(s[i], s[j]) - R_EARTH)]
            if min(margins) < 1e-3:
                continue
            want = (brute_in_for(s[i], s[j], rng_c[i], half_c[i], R_EARTH)
                    and brute_in_for(s[j], s[i], rng_c[j], half_c[j], R_EARTH))
            assert links[i, j] == want


def test_link_graph_rejects_per_sensor_radius():
    with pytest.raises(ValueError, match="occulting_radius must be a scalar or None"):
        link_graph(np.ones((2, 2)) * 7000, 1.0, 1.0, occulting_radius=np.ones(2))
