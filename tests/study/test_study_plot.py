"""plot_metric: numeric, categorical and no-sweep x axes; files written atomically."""

from __future__ import annotations

import numpy as np
import pytest

from ssa.study import Table, aggregate, plot_metric

PNG = b"\x89PNG\r\n\x1a\n"


def _table(x):
    return Table({"point": [0, 0, 1, 1, 2, 2], "p": x, "status": ["ok"] * 6,
                  "m": [1.0, 2.0, 2.0, 3.0, 5.0, 5.5], "q": [0.0, 1.0, 0.0, 1.0, 1.0, 1.0]})


@pytest.mark.parametrize("x", [[0.001, 0.001, 0.01, 0.01, 0.1, 0.1], ["a", "a", "b", "b", "c", "c"]])
def test_numeric_and_categorical(tmp_path, x):
    agg = aggregate(_table(x), by=["point", "p"], metrics=["m", "q"])
    out = tmp_path / "p.png"
    plot_metric(agg, ["m", "q"], "p", out, title="t")
    assert out.read_bytes()[:8] == PNG
    assert [p.name for p in tmp_path.iterdir()] == ["p.png"]


def test_no_sweep_and_svg(tmp_path):
    agg = aggregate(_table([0] * 6), by=["point"], metrics=["m"])
    plot_metric(agg, "m", None, tmp_path / "p.svg")
    assert (tmp_path / "p.svg").read_text().lstrip().startswith("<?xml")


def test_unknown_metric(tmp_path):
    agg = aggregate(_table([0] * 6), by=["point"], metrics=["m"])
    with pytest.raises(KeyError, match="zz_mean"):
        plot_metric(agg, "zz", None, tmp_path / "p.png")
    assert not list(tmp_path.iterdir())


def test_an_existing_file_only_when_told_a_recording_never_a_bad_format_named(tmp_path):
    from ssa.errors import InputError
    from ssa.io.mcap_records import MAGIC

    agg = aggregate(_table([0] * 6), by=["point"], metrics=["m"])
    out, rec = tmp_path / "p.png", tmp_path / "run.mcap"
    out.write_bytes(b"a user's figure")
    rec.write_bytes(MAGIC + b"a recording")
    with pytest.raises(InputError, match=r"^path: .*p.png' exists; give --overwrite \(overwrite=True in Python\)"):
        plot_metric(agg, "m", None, out)
    assert out.read_bytes() == b"a user's figure"
    plot_metric(agg, "m", None, out, overwrite=True)
    assert out.read_bytes()[:8] == PNG
    for overwrite in (False, True):
        with pytest.raises(InputError, match=r"^path: .*run.mcap' is an MCAP recording"):
            plot_metric(agg, "m", None, rec, overwrite=overwrite)
    assert rec.read_bytes() == MAGIC + b"a recording"
    with pytest.raises(InputError, match=r"^path: .*p.mcap'; expected a file name ending in .png, .svg, .pdf"):
        plot_metric(agg, "m", None, tmp_path / "p.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png", "run.mcap"]


def _zero_count_table(x):
    """Two sweep points of a count that is zero in every run (the -0.04..0.04 axis of old) and one that varies."""
    return Table({"point": [0, 0, 1, 1], "p": x, "status": ["ok"] * 4,
                  "misclassified": [0, 0, 0, 0], "false": [0, 3, 1, 0]})


def test_count_axes_are_non_negative_and_two_points_are_not_joined():
    from ssa.study.plot import metric_figure
    from tests.viz.test_plots import assert_readable

    agg = aggregate(_zero_count_table([0.01, 0.01, 0.05, 0.05]), by=["point", "p"],
                    metrics=["misclassified", "false"])
    assert min(agg["false_lo"]) < 0  # the interval of a count can dip below 0 ...
    fig = metric_figure(agg, ["misclassified", "false"], "p")
    assert_readable(fig)  # every series has a legend entry; error-bar caps are the only unlabelled lines
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert lo == 0 and hi >= 1  # ... the axis does not: from 0, at least 0..1
        (series,) = [c for c in ax.containers]
        assert series.lines[0].get_linestyle() == "None"  # two points: markers, no line between them
        assert sorted(ax.get_xticks()) == pytest.approx([0.01, 0.05])  # ticks at the swept values
        bars = series.lines[2][0].get_segments()
        assert min(seg[:, 1].min() for seg in bars) >= 0  # bars clipped at 0


def test_numeric_sweeps_of_three_or_more_points_are_joined_and_categories_are_not():
    from ssa.study.plot import metric_figure

    agg = aggregate(_table([0.001, 0.001, 0.01, 0.01, 0.1, 0.1]), by=["point", "p"], metrics=["m"])
    (series,) = metric_figure(agg, "m", "p").axes[0].containers
    assert series.lines[0].get_linestyle() == "-"
    agg = aggregate(_table(["a", "a", "b", "b", "c", "c"]), by=["point", "p"], metrics=["m"])
    (series,) = metric_figure(agg, "m", "p").axes[0].containers
    assert series.lines[0].get_linestyle() == "None"


def test_series_of_equal_values_sit_side_by_side():
    from ssa.study.plot import metric_figure

    t = Table({"point": [0, 1, 2, 3], "p": [1.0, 2.0, 1.0, 2.0], "q": ["a", "a", "b", "b"], "status": ["ok"] * 4,
               "m": [1.0, 1.0, 1.0, 1.0]})
    agg = aggregate(t, by=["point", "p", "q"], metrics=["m"])
    ax = metric_figure(agg, "m", "p").axes[0]
    a, b = (c.lines[0].get_xdata() for c in ax.containers)
    assert np.all(a < b) and np.allclose((a + b) / 2, [1.0, 2.0])  # dodged about the true values
    assert {"q=a", "q=b"} <= {t.get_text() for t in ax.get_legend().get_texts()}
