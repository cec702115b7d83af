"""ssa.core.outcomes: the first-view / first-correct rule, GEO membership, outcome records."""

from __future__ import annotations

import numpy as np

from orbits.constants import R_GEO
from ssa.core.outcomes import GeoOutcome, advance_first_times, is_geo, no_first_times, outcome_records
from ssa.core.records import ObjectOutcome


def _step(times, t, cells, labels, in_view, decision):
    decision = np.asarray(decision)
    return advance_first_times(times, t, np.asarray(cells), np.asarray(labels), np.asarray(in_view, bool),
                               decision >= 0, decision)


def test_first_view_and_first_correct_with_the_lowest_sensor_row_credited():
    # 2 sensors, 4 cells; objects: 0 in cell 1 (F), 1 in cell 3 (G), 2 outside the domain
    labels = [1, 2, 1]
    times = no_first_times(3, 2)
    view = [[False, True, False, False], [False, False, False, False]]
    undecided = np.full((2, 4), -1)
    times = _step(times, 10.0, [1, 3, -1], labels, view, undecided)
    assert times.first_view[0] == 10.0 and np.isnan(times.first_view[1:]).all()
    assert np.isnan(times.first_correct).all() and (times.first_correct_row == -1).all()
    decision = undecided.copy()
    decision[0, 3] = 2  # sensor row 0 right about object 1
    decision[1, 3] = 2  # and row 1 as well: row 0 is credited
    decision[1, 1] = 2  # row 1 wrong about object 0
    after = _step(times, 20.0, [1, 3, -1], labels, [[True] * 4, [False] * 4], decision)
    np.testing.assert_array_equal(after.first_view, [10.0, 20.0, np.nan])
    np.testing.assert_array_equal(after.first_correct, [np.nan, 20.0, np.nan])
    np.testing.assert_array_equal(after.first_correct_row, [-1, 0, -1])
    np.testing.assert_array_equal(after.first_correct_by, [[np.nan, np.nan], [20.0, 20.0], [np.nan, np.nan]])
    # the input state is not changed; later correct decisions do not move the first times
    assert np.isnan(times.first_correct[1]) and np.isnan(times.first_view[1])
    decision[1, 1] = 1
    later = _step(after, 30.0, [1, 3, -1], labels, [[True] * 4, [True] * 4], decision)
    np.testing.assert_array_equal(later.first_correct, [30.0, 20.0, np.nan])
    np.testing.assert_array_equal(later.first_correct_row, [1, 0, -1])
    np.testing.assert_array_equal(later.first_view, [10.0, 20.0, np.nan])


def test_no_objects_leaves_the_state_alone():
    times = no_first_times(0, 3)
    assert _step(times, 5.0, np.zeros(0, int), np.zeros(0, int), np.zeros((3, 2)), np.full((3, 2), -1)) is times


def test_outcome_records_name_sensors_by_id():
    times = no_first_times(2, 2)._replace(first_view=np.array([5.0, np.nan]), first_correct=np.array([7.0, np.nan]),
                                          first_correct_row=np.array([1, -1]))
    out = outcome_records([100, 101], [1, 2], times, sensor_ids=[11, 12])
    assert out == [ObjectOutcome(id=100, label=1, first_view_s=5.0, first_correct_s=7.0, first_correct_sensor=12),
                   ObjectOutcome(id=101, label=2, first_view_s=None, first_correct_s=None, first_correct_sensor=None)]


def test_is_geo_and_the_geo_outcome_record():
    np.testing.assert_array_equal(is_geo([R_GEO, R_GEO + 49.0, R_GEO + 51.0, R_GEO], [0.0, 1e-3, 0.0, 0.01]),
                                  [True, True, False, False])
    row = GeoOutcome(id=1, label=2, first_view_s=None, first_correct_s=3.0, first_correct_sensor=4, geo=True)
    assert isinstance(row, ObjectOutcome) and row.geo


# -- the kernels against brute force ----------------------------------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ssa.core.outcomes import error_counts, truth_of_cells  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 9), st.lists(st.tuples(st.integers(-1, 8), st.integers(1, 2)), max_size=12), st.randoms())
def test_truth_of_cells_matches_a_brute_force_pass(n_cells, objects, rnd):
    """Each cell takes the label of the smallest-id object inside; shared = cells with >= 2 objects."""
    ids = list(range(100, 100 + len(objects)))
    rnd.shuffle(ids)  # ids in no particular order
    cells = np.array([min(c, n_cells - 1) for c, _ in objects], dtype=np.int64)
    labels = np.array([lab for _, lab in objects], dtype=np.int8)
    truth, shared = truth_of_cells(cells, np.array(ids, dtype=np.int64), labels, n_cells)
    want = np.zeros(n_cells, dtype=np.int8)
    for c in range(n_cells):
        inside = [(ids[i], labels[i]) for i in range(len(objects)) if cells[i] == c]
        if inside:
            want[c] = min(inside)[1]
    assert truth.dtype == np.int8
    np.testing.assert_array_equal(truth, want)
    assert shared == sum(int(np.sum(cells == c) > 1) for c in range(n_cells))


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 4), st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_error_counts_match_a_brute_force_pass(n_sensors, n_cells, seed):
    rng = np.random.default_rng(seed)
    decided = rng.random((n_sensors, n_cells)) < 0.7
    decision = rng.integers(0, 3, (n_sensors, n_cells)).astype(np.int8)
    truth = rng.integers(0, 3, n_cells).astype(np.int8)
    missed, false, miscls = error_counts(decided, decision, truth)
    for s in range(n_sensors):
        pairs = [(int(decision[s, n]), int(truth[n])) for n in range(n_cells) if decided[s, n]]
        assert missed[s] == sum(d == 0 and x > 0 for d, x in pairs)
        assert false[s] == sum(d > 0 and x == 0 for d, x in pairs)
        assert miscls[s] == sum(d > 0 and x > 0 and d != x for d, x in pairs)
