"""A small column table (no pandas needed), CSV/Parquet output, and per-group aggregates.

:class:`Table` holds named 1-D numpy columns of equal length: float64 (NaN = missing),
int64, or str (object arrays). CSV floats are written with ``repr`` so they read back
exactly, and a float column of whole numbers (counts stored as floats so that a failed run
can be NaN) is written as integers. :func:`aggregate` gives, per group, the mean, the
sample standard deviation and a 95 % interval of the mean of every metric column, one
that respects what the metric is (:func:`interval`: counts never below 0, proportions
inside [0, 1]).
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from ssa.io.files import atomic_output, check_data_output, write_atomic


def _column(values: Sequence) -> np.ndarray:
    """A column from Python values: int64 if all ints, float64 if all numbers (None -> NaN), else str."""
    vals = list(values)
    if all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in vals):
        return np.array(vals, dtype=np.int64)
    if all(v is None or (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)))
           for v in vals):
        return np.array([math.nan if v is None else float(v) for v in vals], dtype=np.float64)
    return np.array(["" if v is None else (v if isinstance(v, str) else repr(v)) for v in vals], dtype=object)


class Table:
    """Named columns of equal length, in insertion order."""

    def __init__(self, columns: Mapping[str, Sequence] | None = None):
        self._cols: dict[str, np.ndarray] = {}
        n = None
        for name, values in (columns or {}).items():
            arr = values if isinstance(values, np.ndarray) and values.ndim == 1 else _column(values)
            if n is not None and len(arr) != n:
                raise ValueError(f"column {name!r} has {len(arr)} values; expected {n} like the others")
            n = len(arr)
            self._cols[str(name)] = arr
        self._n = n or 0

    @classmethod
    def from_rows(cls, rows: Iterable[Mapping], columns: Sequence[str] | None = None) -> Table:
        """Rows (dicts) -> table; columns in ``columns`` order, else first appearance. Missing: NaN/""."""
        rows = list(rows)
        if columns is None:
            seen: dict[str, None] = {}
            for r in rows:
                for k in r:
                    seen.setdefault(k, None)
            columns = list(seen)
        return cls({c: [r.get(c) for r in rows] for c in columns})

    # -- access ----------------------------------------------------------------------

    def __len__(self) -> int:
        return self._n

    @property
    def columns(self) -> list[str]:
        return list(self._cols)

    def __contains__(self, name: str) -> bool:
        return name in self._cols

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._cols[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self._cols)}") from None

    def rows(self) -> list[dict]:
        return [{c: _py(a[i]) for c, a in self._cols.items()} for i in range(self._n)]

    def select(self, mask: np.ndarray) -> Table:
        """Rows where ``mask`` is True (or at the given indices)."""
        return Table({c: a[mask] for c, a in self._cols.items()})

    def equals(self, other: Table) -> bool:
        """Same columns in the same order, same values (NaN equals NaN)."""
        if self.columns != other.columns or len(self) != len(other):
            return False
        for c in self.columns:
            a, b = self[c], other[c]
            if a.dtype != b.dtype:
                return False
            if a.dtype.kind == "f":
                if not np.array_equal(a, b, equal_nan=True):
                    return False
            elif not np.array_equal(a, b):
                return False
        return True

    # -- output ----------------------------------------------------------------------

    def to_csv(self, path: str | os.PathLike | None = None, *, overwrite: bool = False) -> str:
        """CSV text with a header row; written atomically to ``path`` if given. An existing
        file is replaced only with ``overwrite``, and an MCAP recording never (InputError)."""
        if path is not None:
            check_data_output(path, "path", overwrite=overwrite)
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(self.columns)
        cols = list(self._cols.values())
        whole = [a.dtype.kind == "f" and _integral(a) for a in cols]
        for i in range(self._n):
            w.writerow([_csv_cell(a[i], as_int) for a, as_int in zip(cols, whole)])
        text = out.getvalue()
        if path is not None:
            write_atomic(path, text.encode("utf-8"))
        return text

    @classmethod
    def read_csv(cls, path_or_text: str | os.PathLike, *, text: bool = False) -> Table:
        """Read a CSV written by :meth:`to_csv` (numeric columns become int64/float64)."""
        data = path_or_text if text else Path(path_or_text).read_text(encoding="utf-8")
        reader = csv.reader(io.StringIO(data))
        header = next(reader)
        raw = list(reader)
        cols = {}
        for j, name in enumerate(header):
            cells = [r[j] for r in raw]
            cols[name] = _parse_column(cells)
        return cls(cols)

    def to_parquet(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Write Parquet (needs pyarrow; an ImportError says so); existing files as :meth:`to_csv`."""
        check_data_output(path, "path", overwrite=overwrite)
        pa, pq = parquet_modules()
        tbl = pa.table({c: (a.tolist() if a.dtype == object else a) for c, a in self._cols.items()})
        with atomic_output(path) as tmp:
            pq.write_table(tbl, str(tmp))

    def write(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """CSV, or Parquet for a ``.parquet`` name; existing files as :meth:`to_csv`."""
        if str(path).endswith(".parquet"):
            self.to_parquet(path, overwrite=overwrite)
        else:
            self.to_csv(path, overwrite=overwrite)

    def __repr__(self) -> str:
        return f"Table({self._n} rows x {len(self._cols)} columns: {', '.join(self.columns[:8])}" + \
            (", ..." if len(self._cols) > 8 else "") + ")"


def parquet_modules():
    """(pyarrow, pyarrow.parquet), or ImportError with an installation hint."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ImportError("writing Parquet needs pyarrow, which is not installed (pip install pyarrow); "
                          "write a .csv file instead") from None
    return pa, pq


def _py(x):
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


def _integral(a: np.ndarray) -> bool:
    """Every finite value of float column ``a`` is a whole number that a float holds exactly."""
    v = a[np.isfinite(a)]
    return bool(np.all((v == np.round(v)) & (np.abs(v) < 2.0**53)))


def _csv_cell(x, as_int: bool = False) -> str:
    if isinstance(x, (float, np.floating)):
        if math.isnan(x):
            return ""
        return str(int(x)) if as_int else repr(float(x))
    return str(x)


def _parse_column(cells: list[str]) -> np.ndarray:
    try:
        if all(c != "" and "." not in c and "e" not in c.lower() and "n" not in c.lower() for c in cells):
            return np.array([int(c) for c in cells], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([math.nan if c == "" else float(c) for c in cells], dtype=np.float64)
    except ValueError:
        return np.array(cells, dtype=object)


# -- aggregates ------------------------------------------------------------------------

#: two-sided confidence level of the intervals
LEVEL = 0.95
#: values of a per-run table's status column: finished, raised, never finished (study interrupted)
OK, FAILED, NOT_RUN = "ok", "failed", "not run"
#: what a metric is, for its interval: a count per run (non-negative integers), a 0/1
#: outcome per run (its mean is a proportion of runs), or any other number
KINDS = ("count", "proportion", "fraction", "nonnegative", "continuous")


def _finite_or_trivial(values) -> tuple[np.ndarray, tuple | None]:
    """The finite values, and the (mean, std, low, high, n) answer when n < 2 settles it."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return v, (math.nan, math.nan, math.nan, math.nan, 0)
    if v.size == 1:
        return v, (float(v[0]), math.nan, math.nan, math.nan, 1)
    return v, None


def mean_and_std(v: np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1) of n >= 2 finite values; the deviation
    is exactly 0 when the values are equal up to rounding (not 2e-17)."""
    mean = float(v.mean())
    if float(np.ptp(v)) <= 8 * np.finfo(np.float64).eps * float(np.abs(v).max()):
        return mean, 0.0
    return mean, float(v.std(ddof=1))


def t_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) of the finite values: Student-t interval of the mean,
    mean -+ t_{(1+level)/2, n-1} s / sqrt(n) with s the sample standard deviation (ddof 1).

    n = 0: all NaN; n = 1: std and interval NaN. Constant values: a zero-width interval.
    """
    from scipy.stats import t as student_t

    v, early = _finite_or_trivial(values)
    if early is not None:
        return early
    n = int(v.size)
    mean, sd = mean_and_std(v)
    half = float(student_t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return mean, sd, mean - half, mean + half, n


def count_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) like :func:`t_interval`, for counts (non-negative values):
    the exact Poisson (Garwood) interval of the mean count, chi2(a/2; 2S)/(2n) ..
    chi2(1-a/2; 2S+2)/(2n) with S the total, widened to the Student-t interval where the
    runs vary more than Poisson counts would, and never below 0. All-zero counts give
    0 .. chi2(1-a/2; 2)/(2n) (about 3.7/n), not a zero-width interval."""
    from scipy.stats import chi2

    v, early = _finite_or_trivial(values)
    if early is not None:
        return early
    if np.any(v < 0):
        raise ValueError(f"counts must be >= 0; got {float(v.min())!r}")
    mean, sd, t_lo, t_hi, n = t_interval(v, level)
    total = float(v.sum())
    a = 1 - level
    p_lo = float(chi2.ppf(a / 2, 2 * total)) / (2 * n) if total > 0 else 0.0
    p_hi = float(chi2.ppf(1 - a / 2, 2 * total + 2)) / (2 * n)
    return mean, sd, max(0.0, min(p_lo, t_lo)), max(p_hi, t_hi), n


def proportion_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) like :func:`t_interval`, for 0/1 outcomes: the Wilson score
    interval of the proportion of ones (inside [0, 1], not zero-width at 0 or 1 of n)."""
    from scipy.stats import binomtest

    v, early = _finite_or_trivial(values)
    if early is not None:
        return early
    if not np.all((v == 0) | (v == 1)):
        raise ValueError("a proportion's values must be 0 or 1")
    mean, sd = mean_and_std(v)
    ci = binomtest(int(v.sum()), int(v.size)).proportion_ci(confidence_level=level, method="wilson")
    return mean, sd, float(ci.low), float(ci.high), int(v.size)


def bootstrap_interval(values: np.ndarray, level: float = LEVEL, *, resamples: int = 2000,
                       rng: np.random.Generator) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) like :func:`t_interval`, but the interval is
    ``scipy.stats.bootstrap``'s (BCa, ``resamples`` resamples drawn from ``rng``; the
    percentile interval where BCa is undefined). It stays inside the data's range, so it
    respects bounds (counts >= 0, proportions in [0, 1]). Constant values: zero width."""
    from scipy.stats import bootstrap

    v, early = _finite_or_trivial(values)
    if early is not None:
        return early
    mean, sd = mean_and_std(v)
    if sd == 0:
        return mean, sd, mean, mean, int(v.size)
    lo = hi = math.nan
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa on tiny samples: degenerate jackknife
            ci = bootstrap((v,), np.mean, confidence_level=level, n_resamples=resamples, method=method,
                           random_state=rng, vectorized=True).confidence_interval
        lo, hi = float(ci.low), float(ci.high)
        if math.isfinite(lo) and math.isfinite(hi):
            break
    return mean, sd, min(lo, mean), max(hi, mean), int(v.size)


def fraction_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) like :func:`t_interval`, for values that are fractions in
    [0, 1] (a share of time per run): the Student-t interval clipped to [0, 1]."""
    return _clipped_t_interval(values, level, 1.0, "fractions must lie in [0, 1]")


def nonnegative_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) like :func:`t_interval`, for values >= 0 that are not rare
    events (a number of objects per run, bounded and often the same in every run): the
    Student-t interval clipped at 0 (constant values: a zero-width interval)."""
    return _clipped_t_interval(values, level, math.inf, "values must be >= 0")


def _clipped_t_interval(values, level: float, high: float, expected: str):
    """The Student-t interval of values in [0, high], clipped to that range; ValueError
    (``expected``, the first value outside) for a value outside it."""
    v, early = _finite_or_trivial(values)
    if early is not None:
        return early
    bad = (v < 0) | (v > high)
    if bad.any():
        raise ValueError(f"{expected}; got {float(v[bad][0])!r}")
    mean, sd, lo, hi, n = t_interval(v, level)
    return mean, sd, max(lo, 0.0), min(hi, high), n


def interval(values: np.ndarray, kind: str = "continuous", level: float = LEVEL, *, method: str = "t",
             resamples: int = 2000, rng: np.random.Generator | None = None) -> tuple[float, float, float, float, int]:
    """(mean, std, low, high, n) of the finite values, by ``method``: "t" gives the
    interval of the ``kind`` (:func:`count_interval`, :func:`proportion_interval`,
    :func:`fraction_interval`, :func:`nonnegative_interval` or :func:`t_interval`); "bootstrap" gives
    :func:`bootstrap_interval` for every kind."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}; got {kind!r}")
    if method == "bootstrap":
        return bootstrap_interval(values, level, resamples=resamples,
                                  rng=np.random.default_rng(0) if rng is None else rng)
    if method != "t":
        raise ValueError(f"method must be 't' or 'bootstrap'; got {method!r}")
    if kind == "count":
        return count_interval(values, level)
    if kind == "proportion":
        return proportion_interval(values, level)
    if kind == "fraction":
        return fraction_interval(values, level)
    if kind == "nonnegative":
        return nonnegative_interval(values, level)
    return t_interval(values, level)


def aggregate(table: Table, by: Sequence[str], metrics: Sequence[str] | None = None, *, level: float = LEVEL,
              method: str = "t", resamples: int = 2000, seed: int = 0, status: str | None = "status",
              kinds: Mapping[str, str] | Callable[[str], str] | None = None) -> Table:
    """One row per distinct value of the ``by`` columns (in order of first appearance).

    Columns: the ``by`` columns, ``runs`` (rows in the group, not counting rows whose
    ``status`` is "not run": an interrupted study), ``failed`` (of those, rows whose
    ``status`` is not "ok"; they are left out of the statistics), then for
    every metric ``<m>_mean``, ``<m>_std``, ``<m>_lo``, ``<m>_hi`` (the ``level`` interval
    of the mean, see :func:`interval`) and ``<m>_n`` (finite values used: a
    time to first correct decision is NaN in runs where it never happened, and ``_n``
    says in how many runs it did). ``metrics``: default every float column not in ``by``.
    ``kinds``: each metric's kind (a mapping or a function of the name; default and
    missing: "continuous"; ``ssa.study.montecarlo.metric_kind`` knows a study's metrics,
    as :meth:`StudyResult.aggregate` uses).
    """
    if method not in ("t", "bootstrap"):
        raise ValueError(f"method must be 't' or 'bootstrap'; got {method!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    for c in by:
        table[c]  # KeyError naming the column
    if metrics is None:
        metrics = [c for c in table.columns if c not in by and table[c].dtype.kind == "f"]
    kind_of = kinds if callable(kinds) else (lambda m: (kinds or {}).get(m, "continuous"))
    keys = list(zip(*(table[c] for c in by))) if by else [()] * len(table)
    groups: dict[tuple, list[int]] = {}
    for i, k in enumerate(keys):
        groups.setdefault(tuple(_py(x) for x in k), []).append(i)
    has_status = bool(status) and status in table
    ok = (table[status] == OK) if has_status else np.ones(len(table), dtype=bool)
    ran = (table[status] != NOT_RUN) if has_status else np.ones(len(table), dtype=bool)
    rng = np.random.default_rng(seed)
    rows = []
    for key, idx in groups.items():
        idx = np.asarray(idx)
        good = idx[ok[idx]]
        row = dict(zip(by, key))
        row["runs"] = int(ran[idx].sum())
        row["failed"] = int(ran[idx].sum() - len(good))
        for m in metrics:
            vals = table[m][good].astype(np.float64)
            mean, sd, lo, hi, n = interval(vals, kind_of(m), level, method=method, resamples=resamples, rng=rng)
            row.update({f"{m}_mean": mean, f"{m}_std": sd, f"{m}_lo": lo, f"{m}_hi": hi, f"{m}_n": n})
        rows.append(row)
    return Table.from_rows(rows)
