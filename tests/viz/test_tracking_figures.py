"""Figures, plot CLI and Foxglove scene of search and track, on one short tracking recording."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader

from cli.main import main
from ssa.errors import InputError
from ssa.replay import open_recording
from ssa.replay import tracking as trk
from ssa.viz import foxglove as fx
from ssa.viz import plots
from ssa.viz import tracking_figures as tf
from tests.viz.test_plots import assert_not_blank, assert_readable, legend_texts

KINDS = ("tracks", "nees", "custody", "looks")


@pytest.fixture(scope="module")
def path(tracking_recording):
    return tracking_recording


@pytest.fixture(scope="module")
def rec(path):
    r = open_recording(path)
    yield r
    r.close()


def _gid(fig, gid):
    found = [a for ax in fig.axes for a in [*ax.lines, *ax.collections, *ax.images] if a.get_gid() == gid]
    assert len(found) == 1, f"{gid}: {len(found)} artists"
    return found[0]


def _visible(fig):
    return [a for a in fig.axes if a.get_visible() and a.get_label() not in ("<colorbar>", tf.TRACK_AXIS)]


@pytest.mark.parametrize("kind", KINDS)
def test_each_tracking_figure_is_readable(rec, kind):
    fig = plots.render(rec, kind)
    assert_readable(fig)
    assert_not_blank(fig, 0.02)
    axes = _visible(fig)
    assert axes and all(a.get_ylabel() for a in axes)
    assert any(a.get_xlabel() == "time [h]" for a in axes)
    assert legend_texts(fig), "no legend"
    assert fig.get_suptitle().startswith("leo-meo-mix: ")
    for a in axes:  # count axes start at 0
        if a.get_ylabel() in ("looks per step", "tracks"):
            assert a.get_ylim()[0] == 0


def test_track_error_panels_are_the_query_values(rec):
    err = trk.track_errors(rec)
    fig = tf.tracks_figure(rec, n_tracks=4)
    chosen = tf.pick_tracks(err, 4)
    assert len(chosen) == 4 and len({int(err.rows.object_ids[err.rows.track_ids == t][-1]) for t in chosen}) == 4
    titles = [a.get_title(loc="left") for a in _visible(fig)]
    for tid in chosen:
        sel = (err.rows.track_ids == tid) & err.has_object
        oid = int(err.rows.object_ids[sel][-1])
        # the error line is against the panel's object only: rows labelled with another object are gaps
        other = err.rows.object_ids[sel] != oid
        want = np.where(other[:, None], np.nan, err.error[sel])
        np.testing.assert_allclose(_gid(fig, f"ex:{tid}").get_ydata(), want[:, 0])
        np.testing.assert_allclose(_gid(fig, f"ey:{tid}").get_ydata(), want[:, 1])
        (title,) = [t for t in titles if t.startswith(f"track {tid} of ")]
        assert f" on O{oid} (" in title
        assert ("labelled with other objects not drawn" in title) == bool(other.any())
        b = _gid(fig, f"bx:{tid}").get_ydata()
        n = sel.sum()
        np.testing.assert_allclose(b[:n], err.bound_xy[sel, 0])
        np.testing.assert_allclose(b[n + 1:], -err.bound_xy[sel, 0])
    assert {"error along x", "\u00b13\u03c3 along x", "error along y", "\u00b13\u03c3 along y"} <= legend_texts(fig)
    only = tf.tracks_figure(rec, 4, n_tracks=2)
    assert all(" of V4 on " in a.get_title(loc="left") for a in _visible(only))


@pytest.mark.parametrize("n", [0, -1, 2.0, True])
def test_tracks_figure_refuses_a_bad_number_of_panels(rec, n):
    with pytest.raises(ValueError, match=r"^n_tracks: .*expected an integer >= 1"):
        tf.tracks_figure(rec, n_tracks=n)


def test_nees_figure_draws_the_mean_and_its_band(rec):
    ne = trk.nees(rec)
    fig = plots.render(rec, "nees")
    line = _gid(fig, "nees")
    np.testing.assert_array_equal(np.isnan(line.get_ydata()), np.isnan(ne.mean_confirmed))
    ok = np.isfinite(ne.mean_confirmed)
    np.testing.assert_allclose(np.asarray(line.get_ydata())[ok], ne.mean_confirmed[ok])
    np.testing.assert_array_equal(_gid(fig, "n_confirmed").get_ydata(), ne.n_confirmed)
    assert _gid(fig, "expected").get_ydata()[0] == 4
    assert fig.axes[0].get_yscale() == "log"
    one = tf.nees_figure(rec, 1)
    r = ne.rows
    n1 = np.bincount(r.pos[(r.sensor_ids == 1) & (r.status == 1) & np.isfinite(ne.value)], minlength=len(ne.t_s))
    np.testing.assert_array_equal(_gid(one, "n_confirmed").get_ydata(), n1)


def test_custody_raster_groups_off_geo_and_geo(rec):
    cu = trk.custody_timeline(rec)
    fig = plots.render(rec, "custody")
    off, geo = _gid(fig, "custody:off-GEO"), _gid(fig, "custody:GEO")
    a_off, a_geo = np.asarray(off.get_array()), np.asarray(geo.get_array())
    assert a_off.shape == ((~cu.geo).sum(), len(cu.t_s)) and a_geo.shape == (cu.geo.sum(), len(cu.t_s))
    np.testing.assert_array_equal(a_off == 3, cu.in_custody[:, ~cu.geo].T)
    np.testing.assert_array_equal(a_geo == 3, cu.in_custody[:, cu.geo].T)
    np.testing.assert_array_equal(a_off == 0, ~cu.tracked[:, ~cu.geo].T & (np.cumsum(cu.tracked[:, ~cu.geo], 0) == 0).T)
    labels = [t.get_text() for t in fig.axes[1].get_yticklabels()]
    j = int(np.flatnonzero(cu.geo)[0])
    assert labels[0].startswith(f"O{cu.object_ids[j]} ")
    assert {v[0] for v in tf.CUSTODY_STATES.values()} <= legend_texts(fig)


def test_looks_panels_stack_track_on_search(rec):
    lk = trk.looks(rec)
    fig = plots.render(rec, "looks")
    axes = _visible(fig)
    assert len(axes) == len(rec.sensor_ids)
    for i, (a, sid) in enumerate(zip(axes, rec.sensor_ids.tolist())):
        total_all = lk.search + lk.track
        title = a.get_title(loc="left")
        # the axis shows every step, or stops at the 99th percentile and names the peak it cuts
        assert a.get_ylim()[0] == 0
        assert a.get_ylim()[1] >= total_all.max() or (
            a.get_ylim()[1] >= np.percentile(total_all, 99) and f"peak {total_all[:, i].max()} off scale" in title)
        assert f"V{sid}" in title and f"{lk.track[:, i].sum()} track" in title
        total = _gid(fig, [g for g in (ln.get_gid() for ln in a.lines) if g.startswith("total:")][0])
        np.testing.assert_array_equal(total.get_ydata(), lk.search[:, i] + lk.track[:, i])


def test_looks_thin_track_band_gets_its_own_axis():
    """Unlimited looks: a few track looks among thousands of search looks are a band too thin
    to see; below TRACK_AXIS_SHARE of the looks they also get a right-hand axis of their own,
    starting at 0 and reaching their peak; a sensor with many track looks or none gets none."""
    t = np.arange(200.0) * 60.0
    search = np.column_stack([np.full(200, 300.0), np.full(200, 4.0), np.full(200, 50.0)])
    track = np.zeros((200, 3))
    track[::10, 0] = 2.0  # 0.07 % of sensor a's looks
    track[:, 1] = 3.0  # 43 % of b's
    fig = tf.draw_looks(t, search, track, sensor_labels=["a", "b", "c"])
    twins = [a for a in fig.axes if a.get_label() == tf.TRACK_AXIS]
    assert len(twins) == 1
    line = _gid(fig, "track-line:a")
    np.testing.assert_array_equal(line.get_ydata(), track[:, 0])
    assert twins[0].get_ylim()[0] == 0 and twins[0].get_ylim()[1] >= 2.0 and twins[0].get_ylabel() == "track looks"
    assert "track looks (right axis)" in legend_texts(fig)


def test_architecture_draws_tracks_and_3_sigma_ellipses(rec):
    step = rec.n_steps - 1
    fig = plots.architecture_figure(rec, step)
    d = trk.tracking_data(rec)
    idx = d.at(int(np.flatnonzero(d.truth_pos == step)[0]))
    live = idx[d.tracks.status[idx] != 2]
    assert live.size
    ax = fig.axes[0]
    theta = float(rec.earth_angle()[step])
    c, s = np.cos(-theta), np.sin(-theta)
    rot = np.array([[c, -s], [s, c]])
    for i in live.tolist():
        tid = int(d.tracks.track_ids[i])
        est = _gid(fig, f"estimate:{tid}")
        np.testing.assert_allclose(np.c_[est.get_xdata(), est.get_ydata()][0] * 1000.0,
                                   rot @ d.tracks.state[i, :2], rtol=1e-9)
        ring = _gid(fig, f"ellipse:{tid}")
        pts = np.c_[ring.get_xdata(), ring.get_ydata()] * 1000.0 @ rot  # back to inertial
        e = pts - d.tracks.state[i, :2]
        P = d.tracks.covariance[i, :2, :2]
        np.testing.assert_allclose(np.einsum("ni,ij,nj->n", e, np.linalg.inv(P), e), 9.0, rtol=1e-5)
    assert not any(a.get_gid() == f"estimate:{int(t)}" for a in ax.lines
                   for t in d.tracks.track_ids[idx[d.tracks.status[idx] == 2]])
    assert "track (hollow: tentative)" in legend_texts(fig)
    assert_readable(fig, legend=False)
    assert not any(str(a.get_gid()).startswith("estimate:") for a in
                   plots.architecture_figure(rec, step, estimates=False).axes[0].lines)


def test_architecture_without_tracking_is_unchanged(tiny_recording):
    with open_recording(tiny_recording) as r:
        assert plots.track_estimates(r, 0) is None
        fig = plots.architecture_figure(r, 0)
        gids = [str(a.get_gid()) for a in fig.axes[0].lines]
        assert not any(g.startswith(("estimate:", "ellipse:")) for g in gids)
        assert not any("3\u03c3" in t or "hollow" in t for t in legend_texts(fig))
        for kind in KINDS:
            with pytest.raises(InputError, match="no tracking topics"):
                plots.render(r, kind)


def test_kernels_name_bad_shapes():
    with pytest.raises(ValueError, match="track"):
        tf.draw_looks(np.arange(3.0), np.zeros((3, 2)), np.zeros((2, 2)), sensor_labels=["a", "b"])
    with pytest.raises(ValueError, match="mean_nees"):
        tf.draw_nees(np.arange(3.0), np.zeros(2), np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="panels"):
        tf.draw_track_errors([])
    with pytest.raises(ValueError, match="codes"):
        tf.draw_custody(np.arange(3.0), np.zeros((3, 2)), object_labels=["a"], geo=[True, False])


@pytest.mark.parametrize("kind", [*KINDS, "architecture"])
def test_plot_cli_tracking_figures_exit_0(path, tmp_path, capsys, kind):
    out = tmp_path / f"{kind}.png"
    assert main(["plot", str(path), "--figure", kind, "-o", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert capsys.readouterr().out.strip() == f"wrote {out}"


@pytest.mark.parametrize("kind", KINDS)
def test_plot_cli_refuses_tracking_figures_without_tracking(tiny_recording, tmp_path, capsys, kind):
    out = tmp_path / f"{kind}.png"
    assert main(["plot", str(tiny_recording), "--figure", kind, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no tracking topics" in err and f"--figure {kind}" in err
    assert not out.exists()


@pytest.mark.parametrize("kind", ["nees", "map", "errors", "tracks"])
def test_plot_cli_frame_applies_to_the_architecture_only(path, tmp_path, capsys, kind):
    out = tmp_path / f"{kind}.png"
    assert main(["plot", str(path), "--figure", kind, "--frame", "inertial", "-o", str(out)]) == 2
    assert f"--frame: does not apply to --figure {kind}" in capsys.readouterr().err
    assert not out.exists()
    arch = tmp_path / "arch.png"
    assert main(["plot", str(path), "--figure", "architecture", "--frame", "inertial", "-o", str(arch)]) == 0
    assert arch.exists()


def test_plot_cli_sensor_does_not_apply_to_custody(path, tmp_path, capsys):
    assert main(["plot", str(path), "--figure", "custody", "--sensor", "1", "-o", str(tmp_path / "c.png")]) == 2
    assert "--sensor: does not apply" in capsys.readouterr().err


def _scenes(path):
    with open(path, "rb") as fh:
        return [(m.log_time, SceneUpdate.FromString(m.data)) for _s, _c, m in
                make_reader(fh).iter_messages(topics=[fx.TOPIC_SCENE])]


def test_foxglove_scene_has_each_sensors_tracks_and_ellipses(rec, path, tmp_path):
    out = tmp_path / "fox.mcap"
    fx.export_foxglove(path, out)
    d = trk.tracking_data(rec)
    scenes = _scenes(out)
    assert len(scenes) == len(d.t_s)
    for k, (_lt, up) in enumerate(scenes):
        ents = {e.id: e for e in up.entities if e.id.startswith(("tracks:", "ellipses:"))}
        sids = rec.sensor_ids.tolist()
        assert sorted(ents) == sorted([f"tracks:{s}" for s in sids] + [f"ellipses:{s}" for s in sids])
        idx = d.at(k)
        for sid in sids:
            mine = idx[(d.tracks.sensor_ids[idx] == sid) & (d.tracks.status[idx] != 2)]
            e, el = ents[f"tracks:{sid}"], ents[f"ellipses:{sid}"]
            assert len(e.spheres) == len(el.spheres) == len(e.texts) == mine.size and not e.lines
            assert [t.text for t in e.texts] == [f"T{t}" for t in d.tracks.track_ids[mine].tolist()]
            for sph, ell, i in zip(e.spheres, el.spheres, mine.tolist()):
                assert (sph.pose.position.x, sph.pose.position.y) == tuple(d.tracks.state[i, :2])
                assert (ell.pose.position.x, ell.pose.position.y) == tuple(d.tracks.state[i, :2])
                # the drawn spheroid's x-y section is the 3-sigma ellipse: R diag(s / 6)^2 R^T = P
                o = ell.pose.orientation
                assert o.x == o.y == 0.0
                phi = 2.0 * np.arctan2(o.z, o.w)
                R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
                P = d.tracks.covariance[i, :2, :2]
                drawn = R @ np.diag([(ell.size.x / 6.0) ** 2, (ell.size.y / 6.0) ** 2]) @ R.T
                np.testing.assert_allclose(drawn, P, rtol=1e-6, atol=1e-9 * np.trace(P))


def test_foxglove_export_without_tracking_adds_no_track_entities(tiny_recording, tmp_path, monkeypatch):
    def never(*_a, **_k):
        raise AssertionError("write_tracks called for a recording without tracking")

    monkeypatch.setattr(fx._SceneWriter, "write_tracks", never)
    out = tmp_path / "fox.mcap"
    fx.export_foxglove(tiny_recording, out)
    scenes = _scenes(out)
    assert scenes and all(sorted(e.id for e in up.entities) == ["links", "objects", "sensors"] for _lt, up in scenes)


def test_tracks_figure_without_confirmed_tracks_says_so(tmp_path, capsys):
    """One 60 s step: no track is confirmed yet. The track-error and NEES figures, which
    draw confirmed tracks only, refuse alike (no blank figure); custody and looks draw."""
    p = tmp_path / "one.mcap"
    assert main(["run", "leo-meo-mix", "--duration", "60", "--set", "tracking.enabled=true", "-q", "-o", str(p)]) == 0
    for kind in ("tracks", "nees"):
        out = tmp_path / f"{kind}.png"
        assert main(["plot", str(p), "--figure", kind, "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert "no confirmed track with an object" in err and "Traceback" not in err
        assert not out.exists()
    for kind in ("custody", "looks"):
        assert main(["plot", str(p), "--figure", kind, "-q", "-o", str(tmp_path / f"{kind}.png")]) == 0


def test_map_draws_only_its_sensors_tracks(rec, tiny_recording):
    step = rec.n_steps - 1
    d = trk.tracking_data(rec)
    idx = d.at(int(np.flatnonzero(d.truth_pos == step)[0]))
    live = idx[d.tracks.status[idx] != 2]
    sid = int(np.bincount(d.tracks.sensor_ids[live]).argmax())
    fig = plots.map_figure(rec, sid, step)
    drawn = {int(str(a.get_gid()).split(":")[1]) for a in fig.axes[0].lines if str(a.get_gid()).startswith("estimate:")}
    assert drawn == set(d.tracks.track_ids[live[d.tracks.sensor_ids[live] == sid]].tolist()) != set()
    assert {"track (black: tentative)", "3\u03c3 position ellipse"} <= legend_texts(fig)
    assert_readable(fig, legend=False)
    with open_recording(tiny_recording) as r:
        plain = plots.map_figure(r)
        assert not any(str(a.get_gid()).startswith(("estimate:", "ellipse:")) for a in plain.axes[0].lines)
        assert "3\u03c3 position ellipse" not in legend_texts(plain)


def test_architecture_labels_keep_clear_of_each_other(rec):
    """leo-meo-mix crowds 20 LEO objects round the Earth: labels that would overlap a drawn
    one are left out and counted in a note; every sensor keeps its label."""
    fig = plots.architecture_figure(rec, rec.n_steps - 1)
    ax = fig.axes[0]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    labels = [t for t in ax.texts if t.get_gid() != "labels-left-out"]
    names = [t.get_text() for t in labels]
    assert {f"V{s}" for s in rec.sensor_ids.tolist()} <= set(names)
    labels_o = [t for t in labels if t.get_text().startswith("O")]
    boxes = [t.get_window_extent(r) for t in labels_o]
    overlaps = [(i, j) for i in range(len(boxes)) for j in range(i) if boxes[i].overlaps(boxes[j])]
    assert overlaps == [], [(labels_o[i].get_text(), boxes[i], labels_o[j].get_text(), boxes[j]) for i, j in overlaps]
    note = [t for t in ax.texts if t.get_gid() == "labels-left-out"]
    left_out = len(rec.object_ids) - sum(n.startswith("O") for n in names)
    assert left_out > 0 and len(note) == 1 and note[0].get_text().startswith(f"{left_out} object labels left out")
