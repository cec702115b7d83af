"""The column table: CSV round trip, equality with NaN; aggregates on hand-made tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssa.study import Table, aggregate, bootstrap_interval, t_interval
from ssa.study.montecarlo import metric_kind
from ssa.study.table import NOT_RUN, count_interval, interval, mean_and_std, proportion_interval

#: Student-t 0.975 quantiles from a printed table (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2)
T975 = {1: 12.706, 2: 4.303, 4: 2.776, 9: 2.262, 19: 2.093}


def hand_table() -> Table:
    return Table({
        "point": [0, 0, 0, 0, 0, 1, 1, 1, 1, 2],
        "gamma": [0.01] * 5 + [0.1] * 4 + [0.5],
        "status": ["ok"] * 5 + ["ok", "ok", "failed", "ok", "ok"],
        "x": [1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 10.0, 99.0, math.nan, 7.0],
        "y": [0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 4.0, math.nan, 6.0, 1.0],
    })


def test_t_interval_against_printed_quantiles():
    for df, q in T975.items():
        v = np.arange(df + 1, dtype=float) ** 1.5
        mean, sd, lo, hi, n = t_interval(v)
        assert n == df + 1
        assert mean == pytest.approx(v.sum() / n)
        assert sd == pytest.approx(math.sqrt(((v - v.mean()) ** 2).sum() / df))
        assert (hi - mean) == pytest.approx(q * sd / math.sqrt(n), rel=2e-4)
        assert (mean - lo) == pytest.approx(hi - mean)


def test_aggregate_hand_made():
    agg = aggregate(hand_table(), by=["point", "gamma"], metrics=["x", "y"])
    assert list(agg["point"]) == [0, 1, 2] and list(agg["gamma"]) == [0.01, 0.1, 0.5]
    assert list(agg["runs"]) == [5, 4, 1] and list(agg["failed"]) == [0, 1, 0]
    # group 0: x = 1..5 -> mean 3, s = sqrt(2.5), half width t(0.975, 4) s / sqrt(5)
    assert agg["x_mean"][0] == 3.0 and agg["x_n"][0] == 5
    assert agg["x_std"][0] == pytest.approx(math.sqrt(2.5))
    assert agg["x_hi"][0] - 3.0 == pytest.approx(2.776 * math.sqrt(2.5) / math.sqrt(5), rel=2e-4)
    # y = 0,0,1,1,1 -> mean 0.6, s^2 = 0.3
    assert agg["y_mean"][0] == pytest.approx(0.6) and agg["y_std"][0] == pytest.approx(math.sqrt(0.3))
    # group 1: the failed row (x = 99) is left out, the NaN is not counted
    assert agg["x_mean"][1] == 10.0 and agg["x_n"][1] == 2 and agg["x_std"][1] == 0.0
    assert agg["x_lo"][1] == agg["x_hi"][1] == 10.0
    assert agg["y_mean"][1] == 4.0 and agg["y_n"][1] == 3
    assert agg["y_hi"][1] - 4.0 == pytest.approx(4.303 * 2.0 / math.sqrt(3), rel=2e-4)
    # group 2: one value, no spread or interval
    assert agg["x_mean"][2] == 7.0 and agg["x_n"][2] == 1
    assert all(math.isnan(agg[c][2]) for c in ("x_std", "x_lo", "x_hi"))


def test_aggregate_default_metrics_and_errors():
    agg = aggregate(hand_table(), by=["point"])
    assert {"gamma_mean", "x_mean", "y_mean"} <= set(agg.columns)  # every float column not grouped
    with pytest.raises(KeyError, match="nope"):
        aggregate(hand_table(), by=["nope"])
    with pytest.raises(ValueError, match="method"):
        aggregate(hand_table(), by=["point"], method="jackknife")


def test_all_nan_metric():
    t = Table({"point": [0, 0], "status": ["ok", "ok"], "z": [math.nan, math.nan]})
    agg = aggregate(t, by=["point"])
    assert agg["z_n"][0] == 0 and math.isnan(agg["z_mean"][0])


def test_bootstrap_close_to_normal_theory_and_reproducible():
    rng = np.random.default_rng(3)
    v = rng.normal(5.0, 2.0, 400)
    mean, sd, lo, hi, n = bootstrap_interval(v, resamples=4000, rng=np.random.default_rng(1))
    half = 1.96 * v.std(ddof=1) / math.sqrt(n)
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.1)
    assert lo < mean < hi
    again = bootstrap_interval(v, resamples=4000, rng=np.random.default_rng(1))
    assert again == (mean, sd, lo, hi, n)
    assert bootstrap_interval(np.full(10, 2.5), rng=np.random.default_rng(0))[2:4] == (2.5, 2.5)
    agg = aggregate(hand_table(), by=["point"], metrics=["x"], method="bootstrap", seed=5)
    assert agg["x_lo"][0] >= 1.0 and agg["x_hi"][0] <= 5.0  # percentile interval stays in the data's range


def test_csv_round_trip_exact(tmp_path):
    t = Table({"point": [0, 1], "name": ["a", "b,c"], "v": [0.1 + 0.2, math.nan], "w": [1e-300, -2.5]})
    path = tmp_path / "t.csv"
    text = t.to_csv(path)
    assert text.splitlines()[0] == "point,name,v,w"
    assert path.read_text() == text
    back = Table.read_csv(path)
    assert back.equals(t)
    assert back["v"][0] == 0.1 + 0.2  # repr round trip, not rounded
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


@pytest.mark.parametrize("write", ["to_csv", "write"])
def test_an_existing_file_is_replaced_only_when_told_and_a_recording_never(tmp_path, write):
    from ssa.errors import InputError
    from ssa.io.mcap_records import MAGIC

    t = Table({"point": [0, 1], "v": [0.5, 1.5]})
    out, rec = tmp_path / "t.csv", tmp_path / "run.mcap"
    out.write_text("a user's table")
    rec.write_bytes(MAGIC + b"a recording")
    with pytest.raises(InputError, match=r"^path: .*t.csv' exists; give --overwrite \(overwrite=True in Python\)"):
        getattr(t, write)(out)
    assert out.read_text() == "a user's table"
    getattr(t, write)(out, overwrite=True)
    assert Table.read_csv(out).equals(t)
    for overwrite in (False, True):
        with pytest.raises(InputError, match=r"^path: .*run.mcap' is an MCAP recording"):
            getattr(t, write)(rec, overwrite=overwrite)
    assert rec.read_bytes() == MAGIC + b"a recording"
    with pytest.raises(InputError, match=r"^path: '' is empty"):
        t.to_csv("")
    assert t.to_csv() == out.read_text()  # no path: the text only
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap", "t.csv"]


def test_equals_and_from_rows():
    rows = [{"a": 1, "b": 2.0}, {"a": 2, "c": "x"}]
    t = Table.from_rows(rows)
    assert t.columns == ["a", "b", "c"]
    assert math.isnan(t["b"][1]) and t["c"][0] == ""
    assert t.equals(Table.from_rows(rows))
    assert not t.equals(Table.from_rows(rows, ["a", "c", "b"]))
    assert t.rows()[0] == {"a": 1, "b": 2.0, "c": ""}
    with pytest.raises(ValueError, match="column 'y'"):
        Table({"x": [1, 2], "y": [1]})


def test_parquet(tmp_path):
    t = Table({"point": [0, 1], "v": [1.5, math.nan], "s": ["ok", "failed"]})
    try:
        import pyarrow.parquet as pq
    except ImportError:
        with pytest.raises(ImportError, match="pip install pyarrow"):
            t.to_parquet(tmp_path / "t.parquet")
        assert not list(tmp_path.iterdir())
        return
    t.to_parquet(tmp_path / "t.parquet")
    back = pq.read_table(tmp_path / "t.parquet").to_pydict()
    assert back["point"] == [0, 1] and back["s"] == ["ok", "failed"]


from hypothesis import given, settings, strategies as st  # noqa: E402

_vals = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=30)


@settings(max_examples=60, deadline=None)
@given(_vals, st.randoms(use_true_random=False))
def test_t_interval_properties(values, rnd):
    mean, sd, lo, hi, n = t_interval(np.array(values))
    assert n == len(values)
    assert lo <= mean + 1e-9 * (1 + abs(mean)) and mean <= hi + 1e-9 * (1 + abs(mean))
    shuffled = list(values)
    rnd.shuffle(shuffled)
    m2, sd2, lo2, hi2, _ = t_interval(np.array(shuffled))
    assert m2 == pytest.approx(mean, abs=1e-6) and sd2 == pytest.approx(sd, rel=1e-9, abs=1e-6)
    # shifting the data shifts the interval
    m3, _, lo3, hi3, _ = t_interval(np.array(values) + 10.0)
    assert m3 == pytest.approx(mean + 10.0, abs=1e-6) and (hi3 - lo3) == pytest.approx(hi - lo, rel=1e-6, abs=1e-6)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.floats(-100, 100, allow_nan=False)), min_size=1, max_size=40),
       st.randoms(use_true_random=False))
def test_aggregate_independent_of_row_order(rows, rnd):
    """Groups come out in order of first appearance; their statistics do not depend on row order."""
    def agg_of(rs):
        t = Table({"g": [g for g, _ in rs], "status": ["ok"] * len(rs), "v": [v for _, v in rs]})
        a = aggregate(t, by=["g"], metrics=["v"])
        return {g: (a["v_mean"][i], a["v_n"][i]) for i, g in enumerate(a["g"])}

    shuffled = list(rows)
    rnd.shuffle(shuffled)
    a, b = agg_of(rows), agg_of(shuffled)
    assert a.keys() == b.keys()
    for g in a:
        assert a[g][1] == b[g][1] == sum(1 for k, _ in rows if k == g)
        assert a[g][0] == pytest.approx(b[g][0], abs=1e-9)


# -- intervals that respect the quantity --------------------------------------------------------------------------------

def test_count_interval_never_below_zero():
    # two runs with 0 and 5 missed detections: the t interval is 2.5 [-29.3, 34.3]
    assert t_interval(np.array([0.0, 5.0]))[2] < 0
    mean, sd, lo, hi, n = count_interval(np.array([0.0, 5.0]))
    assert (mean, n) == (2.5, 2) and lo == 0.0 and hi == pytest.approx(t_interval(np.array([0.0, 5.0]))[3])
    # all zero: not a zero-width interval but the exact Poisson one, 0 .. chi2(0.975; 2) / (2 n) = 3.689 / n
    assert count_interval(np.zeros(4))[2:4] == (0.0, pytest.approx(3.6889 / 4, rel=1e-4))
    # Poisson-like counts with many runs: close to the normal approximation of the Poisson mean
    rng = np.random.default_rng(4)
    v = rng.poisson(3.0, 400).astype(float)
    _, _, lo, hi, _ = count_interval(v)
    assert lo < v.mean() < hi and (hi - lo) / 2 == pytest.approx(1.96 * math.sqrt(v.mean() / 400), rel=0.15)
    with pytest.raises(ValueError, match=">= 0"):
        count_interval(np.array([1.0, -1.0]))


def test_proportion_interval_is_wilson():
    v = np.array([1.0] * 3 + [0.0] * 7)
    mean, _, lo, hi, n = proportion_interval(v)
    z, p = 1.959963984540054, 0.3  # Wilson score interval by hand
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert mean == 0.3 and lo == pytest.approx(centre - half) and hi == pytest.approx(centre + half)
    assert proportion_interval(np.ones(5))[2:4] == (pytest.approx(0.5655, abs=1e-4), 1.0)  # not [1, 1]
    with pytest.raises(ValueError, match="0 or 1"):
        proportion_interval(np.array([0.5, 1.0]))


def test_standard_deviation_of_equal_values_is_zero():
    """Equal values up to rounding give sd = 0 (not 2.2e-17, printed as a standard error)."""
    v = np.array([0.1 + 0.2, 0.3, 0.3])
    assert np.std(v, ddof=1) > 0 and mean_and_std(v)[1] == 0.0
    assert t_interval(v)[2] == t_interval(v)[3]
    assert mean_and_std(np.array([1.0, 2.0]))[1] == pytest.approx(math.sqrt(0.5))


def test_interval_by_kind_and_method():
    v = np.array([0.0, 0.0, 1.0])
    assert interval(v, "count") == count_interval(v)
    assert interval(v, "proportion") == proportion_interval(v)
    assert interval(v) == t_interval(v)
    boot = interval(np.array([0.0, 0.0, 1.0, 3.0]), "count", method="bootstrap", rng=np.random.default_rng(2))
    assert 0.0 <= boot[2] <= boot[3] <= 3.0
    with pytest.raises(ValueError, match="kind"):
        interval(v, "ratio")


def test_aggregate_with_kinds_and_not_run_rows():
    t = Table({"point": [0, 0, 0, 0], "status": ["ok", "ok", "failed", NOT_RUN],
               "missed": [0.0, 5.0, math.nan, math.nan], "hit": [1.0, 0.0, math.nan, math.nan]})
    agg = aggregate(t, by=["point"], kinds={"missed": "count", "hit": "proportion"})
    assert list(agg["runs"]) == [3] and list(agg["failed"]) == [1]  # the not-run row is not a run
    assert agg["missed_lo"][0] == 0.0 and 0.0 < agg["hit_lo"][0] < 0.5 < agg["hit_hi"][0] < 1.0
    same = aggregate(t, by=["point"], kinds=lambda m: {"missed": "count"}.get(m, "proportion"))
    assert same.equals(agg)


def test_metric_kinds_of_the_per_run_table():
    assert [metric_kind(m) for m in ("missed", "errors", "s3_false", "s1_misclassified")] == ["count"] * 4
    assert [metric_kind(m) for m in ("geo_all_final_correct", "o12_final_correct", "o1_final_wrong")] == \
        ["proportion"] * 3
    assert [metric_kind(m) for m in ("J_mean", "steps", "observations", "s3_J", "o1_first_view_s", "track_looks",
                                     "error_median_km")] == ["continuous"] * 7
    assert [metric_kind(m) for m in ("custody_mean", "custody_min")] == ["fraction"] * 2
    assert [metric_kind(m) for m in ("objects_viewed", "objects_correct", "objects_final_correct",
                                     "geo_final_correct", "objects_tracked")] == ["nonnegative"] * 5


def test_a_number_of_objects_gets_a_t_interval_clipped_at_0_not_a_poisson_one():
    """3 objects viewed in every one of 20 runs is 3 [3, 3] (the Poisson interval said
    [2.29, 3.86], and for 4 objects in 4 runs reached past 6); a spread is the t interval,
    never below 0."""
    from scipy.stats import t as student_t

    assert interval(np.full(20, 3.0), "nonnegative") == (3.0, 0.0, 3.0, 3.0, 20)
    assert interval(np.full(20, 3.0), "count")[3] > 3.5  # what it was given before
    v = np.array([0.0, 1.0])
    mean, sd, lo, hi, n = interval(v, "nonnegative")
    assert (mean, lo, n) == (0.5, 0.0, 2) and hi == pytest.approx(0.5 + student_t.ppf(0.975, 1) * sd / np.sqrt(2))
    with pytest.raises(ValueError, match="values must be >= 0; got -1.0"):
        interval(np.array([1.0, -1.0]), "nonnegative")


def test_a_fraction_interval_is_the_t_interval_inside_0_1():
    from scipy.stats import t as student_t

    v = np.array([1.0, 1.0, 0.98, 0.9, 1.0])  # custody shares near 1: the t interval's top is above 1
    mean, sd, lo, hi, n = interval(v, "fraction")
    half = student_t.ppf(0.975, 4) * np.std(v, ddof=1) / np.sqrt(5)
    assert (mean, n) == (pytest.approx(v.mean()), 5) and v.mean() + half > 1.0
    assert lo == pytest.approx(v.mean() - half) and hi == 1.0
    assert interval(np.array([0.0, 0.02, 0.0]), "fraction")[2] == 0.0
    with pytest.raises(ValueError, match="fractions must lie in \\[0, 1\\]; got 1.5"):
        interval(np.array([0.5, 1.5]), "fraction")


def test_csv_writes_whole_numbers_as_integers():
    t = Table({"point": [0, 1], "missed": [3.0, math.nan], "J": [0.25, 1.0], "big": [1e20, 2.0]})
    lines = t.to_csv().splitlines()
    assert lines[1:] == ["0,3,0.25,1e+20", "1,,1.0,2.0"]  # 1e20 is not written as 100000000000000000000
    back = Table.read_csv(t.to_csv(), text=True)
    assert back["missed"][0] == 3.0 and math.isnan(back["missed"][1]) and back.equals(t)
