"""Foxglove export: decodes with the published schemas, one scene per step, geometry against the recording."""

from __future__ import annotations

import warnings

import math
from collections import Counter, defaultdict

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import build_file_descriptor_set

from cli.main import main
from orbits.constants import R_EARTH
from ssa.viz import foxglove as fx
from ssa.core.grid import PolarGrid
from ssa.errors import InputError
from ssa.io.writer import array, read_messages


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("fox") / "run.mcap"
    assert main(["run", "sbss-paper", "--duration", "21600", "--step", "300", "-q", "-o", str(path)]) == 0
    return path


def _n_steps(path) -> int:
    return sum(1 for _ in read_messages(path, ["/ssa/truth"]))


@pytest.fixture(scope="module")
def exported(recording):
    out = recording.with_name("fox.mcap")
    res = fx.export_foxglove(recording, out)
    return recording, out, res


def _raw(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        msgs = [(ch.topic, m.log_time, m.sequence, bytes(m.data), sch.name if sch else "") for sch, ch, m in
                reader.iter_messages(log_time_order=False)]
    return meta, msgs


# ---------------------------------------------------------------------------------
# geometry helpers
# ---------------------------------------------------------------------------------


def test_quaternion_z_rotates_the_x_axis_by_the_angle():
    for ang in [0.0, 0.3, math.pi, -2.0, 7.0]:
        x, y, z, w = fx.quaternion_z(ang)
        assert x == y == 0 and math.isclose(z * z + w * w, 1.0)
        # rotate (1, 0, 0) by q: v' = v + 2w (q x v) + 2 q x (q x v), for q = (0, 0, z)
        qv = np.array([0.0, 0.0, z])
        v = np.array([1.0, 0.0, 0.0])
        t = 2 * np.cross(qv, v)
        out = v + w * t + np.cross(qv, t)
        assert np.allclose(out, [math.cos(ang), math.sin(ang), 0.0])


@pytest.mark.parametrize("step_deg", [1.0, 5.0, 30.0])
def test_cell_triangles_tile_the_chord_polygon_of_each_cell(step_deg):
    grid = PolarGrid.uniform(4, 12, r_max=50000.0)
    cells = np.array([0, 5, 13, 47])
    tri = fx.cell_triangles(grid.r_inner[cells], grid.r_outer[cells], grid.theta_start[cells], grid.theta_end[cells],
                            math.radians(step_deg))
    n = math.ceil(30.0 / step_deg - 1e-9)
    assert tri.shape == (2 * n * cells.size, 3, 2)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    per_cell = area.reshape(cells.size, -1).sum(1)
    w = math.radians(30.0)
    expected = 0.5 * (grid.r_outer[cells] ** 2 - grid.r_inner[cells] ** 2) * n * math.sin(w / n)
    assert np.allclose(per_cell, expected, rtol=1e-12)
    # and the polygon converges to the exact annular sector (area from PolarGrid)
    if step_deg == 1.0:
        assert np.allclose(per_cell, grid.areas[cells], rtol=1e-4)
    # every triangle lies in its cell (centroids, by the grid's own lookup)
    cen = tri.mean(axis=1)
    assert np.array_equal(grid.cell_of(cen), np.repeat(cells, 2 * n))


def test_grid_segments_outline_each_edge_once():
    n_rings, n_sectors = 3, 8
    grid = PolarGrid.uniform(n_rings, n_sectors, r_max=40000.0)
    segs = fx.grid_segments(grid.r_inner, grid.r_outer, grid.theta_start, grid.theta_end, math.radians(15.0))
    n_arc = 3  # 45 deg sectors in 15 deg chords
    assert segs.shape == ((n_rings + 1) * n_sectors * n_arc + n_sectors * n_rings, 2, 2)
    r = np.hypot(segs[..., 0], segs[..., 1])
    radii = np.unique(np.round(np.concatenate([grid.r_inner, grid.r_outer]), 6))
    assert np.all(np.min(np.abs(r[..., None] - radii), axis=-1) < 1e-6)


def test_circle_points():
    p = fx.circle_points(42164.17, 64)
    assert p.shape == (64, 2) and np.allclose(np.hypot(p[:, 0], p[:, 1]), 42164.17)


# ---------------------------------------------------------------------------------
# the export
# ---------------------------------------------------------------------------------


def test_export_copies_every_original_message_and_metadata(exported):
    src, out, res = exported
    meta_in, msgs_in = _raw(src)
    meta_out, msgs_out = _raw(out)
    original = [m for m in msgs_out if not m[0].startswith("/foxglove/")]
    assert Counter(original) == Counter(msgs_in)
    assert res.copied_messages == len(msgs_in)
    assert {k: v for k, v in meta_out.items() if k != "ssa-sim-foxglove"} == meta_in
    assert meta_out["ssa-sim-foxglove"]["steps"] == str(res.steps)
    assert not res.truncated


def test_export_has_one_scene_update_and_one_transform_per_step(exported):
    src, out, res = exported
    steps = [(msg.step, t) for _, t, msg in read_messages(src, ["/ssa/truth"])]
    _, msgs = _raw(out)
    scene = [(m[2], m[1]) for m in msgs if m[0] == fx.TOPIC_SCENE]
    tf = [(m[2], m[1]) for m in msgs if m[0] == fx.TOPIC_TF]
    assert sorted(scene) == steps and sorted(tf) == steps and res.steps == len(steps) > 50
    assert [m[4] for m in msgs if m[0] == fx.TOPIC_SCENE][0] == "foxglove.SceneUpdate"
    assert [m[4] for m in msgs if m[0] == fx.TOPIC_TF][0] == "foxglove.FrameTransforms"
    assert sum(m[0] == fx.TOPIC_STATIC for m in msgs) == 1


def test_embedded_schemas_are_the_published_ones(exported):
    _, out, _ = exported
    with open(out, "rb") as fh:
        summary = make_reader(fh).get_summary()
    by_name = {s.name: s for s in summary.schemas.values()}
    for cls in (SceneUpdate, FrameTransforms):
        s = by_name[cls.DESCRIPTOR.full_name]
        assert s.encoding == "protobuf"
        assert s.data == build_file_descriptor_set(cls).SerializeToString()


def test_scene_matches_the_recorded_truth_and_sensors(exported):
    src, out, _ = exported
    truth = {m.step: m for _, _, m in read_messages(src, ["/ssa/truth"])}
    sensors = {m.step: m for _, _, m in read_messages(src, ["/ssa/sensors"])}
    links = {m.step: m for _, _, m in read_messages(src, ["/ssa/links"])}
    _, msgs = _raw(out)
    n_links = 0
    for topic, _t, seq, data, _ in msgs:
        if topic == fx.TOPIC_TF:
            (tr,) = FrameTransforms.FromString(data).transforms
            assert (tr.parent_frame_id, tr.child_frame_id) == ("inertial", "earth_fixed")
            q = np.array([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w])
            th = truth[seq].earth_angle_rad
            assert np.allclose(q, [0, 0, math.sin(th / 2), math.cos(th / 2)])
        if topic != fx.TOPIC_SCENE:
            continue
        up = SceneUpdate.FromString(data)
        ent = {e.id: e for e in up.entities}
        assert set(ent) == {"objects", "sensors", "links"}
        assert all(e.frame_id == "inertial" for e in up.entities)
        objs = truth[seq].objects
        got = np.array([[s.pose.position.x, s.pose.position.y] for s in ent["objects"].spheres])
        assert np.allclose(got, [[o.x_km, o.y_km] for o in objs])
        g = [s for s, o in zip(ent["objects"].spheres, objs) if o.label == 2]
        f = [s for s, o in zip(ent["objects"].spheres, objs) if o.label == 1]
        assert g and f and all(s.color.r > 0.8 for s in g) and all(s.color.r < 0.2 for s in f)
        sens = sensors[seq].sensors
        space = [s for s in sens if s.kind == "space"]
        ground = [s for s in sens if s.kind == "ground"]
        assert np.allclose([[s.pose.position.x, s.pose.position.y] for s in ent["sensors"].spheres],
                           [[s.x_km, s.y_km] for s in space])
        assert np.allclose([[c.pose.position.x, c.pose.position.y] for c in ent["sensors"].cubes],
                           [[s.x_km, s.y_km] for s in ground])
        assert {t.text for t in ent["sensors"].texts} == {f"V{s.id}" for s in sens}
        p = array(links[seq], "a").size
        pts = sum(len(ln.points) for ln in ent["links"].lines)
        assert pts == 2 * p
        n_links += p
        assert up.entities[0].timestamp.ToNanoseconds() == _t


def test_links_are_lines_between_the_linked_sensors(tmp_path):
    rec = tmp_path / "geo.mcap"
    assert main(["run", "--builtin", "geo-belt", "--duration", "10800", "--step", "300", "-q", "-o", str(rec)]) == 0
    fx.export_foxglove(rec, tmp_path / "geo_fox.mcap")
    links = {m.step: (array(m, "a"), array(m, "b")) for _, _, m in read_messages(rec, ["/ssa/links"])}
    pos = {m.step: {s.id: (s.x_km, s.y_km) for s in m.sensors} for _, _, m in read_messages(rec, ["/ssa/sensors"])}
    _, msgs = _raw(tmp_path / "geo_fox.mcap")
    total = 0
    for topic, _, seq, data, _ in msgs:
        if topic != fx.TOPIC_SCENE:
            continue
        (ent,) = [e for e in SceneUpdate.FromString(data).entities if e.id == "links"]
        got = np.array([[p.x, p.y] for ln in ent.lines for p in ln.points]).reshape(-1, 2, 2)
        a, b = links[seq]
        want = np.array([[pos[seq][int(i)], pos[seq][int(j)]] for i, j in zip(a, b)]).reshape(-1, 2, 2)
        assert np.allclose(got, want)
        total += a.size
    assert total > 0  # geo-belt links within 3 h


def test_fields_of_regard_follow_the_recording_through_seeks(exported):
    """At every step, the latest message of each sensor's topic covers exactly its recorded cells."""
    src, out, res = exported
    domain = next(m for _, _, m in read_messages(src, ["/ssa/domain"]))
    grid = PolarGrid.uniform(domain.n_rings, domain.n_sectors, r_min=float(array(domain, "r_inner_km")[0]),
                             r_max=float(array(domain, "r_outer_km")[-1]))
    assert np.allclose(grid.r_inner, array(domain, "r_inner_km"))
    _, msgs = _raw(out)
    latest = defaultdict(list)  # sensor id -> [(step, cells)]
    for topic, _, seq, data, _ in msgs:
        if topic.startswith(fx.TOPIC_FOR_PREFIX):
            sid = int(topic[len(fx.TOPIC_FOR_PREFIX):])
            (e,) = SceneUpdate.FromString(data).entities
            assert e.frame_id == "earth_fixed" and e.frame_locked and e.id == f"field_of_regard:{sid}"
            pts = np.array([[p.x, p.y] for t in e.triangles for p in t.points]).reshape(-1, 3, 2)
            cells = np.unique(grid.cell_of(pts.mean(axis=1))) if pts.size else np.zeros(0, int)
            latest[sid].append((seq, cells))
    changes = 0
    for _, _, msg in read_messages(src, ["/ssa/sensors"]):
        for s in msg.sensors:
            hist = [c for st, c in latest[s.id] if st <= msg.step]
            assert hist, f"sensor {s.id}: no field-of-regard message by step {msg.step}"
            assert np.array_equal(hist[-1], np.unique(array(s, "field_of_regard")))
    for sid, hist in latest.items():
        changes += len(hist)
    kinds = {s.id: s.kind for s in next(m for _, _, m in read_messages(src, ["/ssa/sensors"])).sensors}
    assert all(len(latest[s]) == 1 for s, k in kinds.items() if k == "ground")  # fixed cells: one message
    assert len(latest[1]) > 1 and changes < 5 * res.steps  # the space sensor's region moves


def test_static_scene_has_earth_geo_grid_and_orbits(exported):
    src, out, _ = exported
    _, msgs = _raw(out)
    (data,) = [m[3] for m in msgs if m[0] == fx.TOPIC_STATIC]
    ent = {e.id: e for e in SceneUpdate.FromString(data).entities}
    assert ent["earth"].frame_id == "earth_fixed" and ent["earth"].frame_locked
    assert ent["earth"].spheres[0].size.x == pytest.approx(2 * R_EARTH)
    assert ent["grid"].frame_id == "earth_fixed" and len(ent["grid"].lines[0].points) % 2 == 0
    assert {"orbit:object:1", "orbit:object:2", "orbit:object:3", "orbit:object:4", "orbit:sensor:1"} <= set(ent)
    # the GEO object's orbit is a circle through its position
    truth0 = next(m for _, _, m in read_messages(src, ["/ssa/truth"]))
    o1 = next(o for o in truth0.objects if o.id == 1)
    pts = np.array([[p.x, p.y] for p in ent["orbit:object:1"].lines[0].points])
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), math.hypot(o1.x_km, o1.y_km), rtol=1e-9)


def test_export_decodes_with_the_plain_reader_and_decoder_factory(exported):
    src, out, _ = exported
    n = _n_steps(src)
    with open(out, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        kinds = Counter((ch.topic.split("/")[1], type(m).__name__) for _, ch, _, m in reader.iter_decoded_messages())
    assert kinds[("foxglove", "SceneUpdate")] > n and kinds[("foxglove", "FrameTransforms")] == n
    assert kinds[("ssa", "Truth")] == n


def test_partial_input_exports_what_is_complete(tmp_path):
    from ssa.sim.build import build_world
    from ssa.io.writer import Recorder
    from ssa.scenario import load_scenario
    from ssa.sim.loop import simulate

    scenario = load_scenario("sbss-paper").with_overrides(duration_s=7200.0, step_s=300.0)
    world, run = build_world(scenario, command_line="test")
    path = tmp_path / "chunked.mcap"
    rec = Recorder(path, run, flush_seconds=0)  # one chunk per step, as a long run flushes
    result = simulate(world, record=rec)
    rec.close(outcomes=result.outcomes)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])  # a killed run: no index, no footer, a record cut in half
    res = fx.export_foxglove(cut, tmp_path / "out.mcap")
    assert res.truncated and 0 < res.steps < _n_steps(path)
    _, msgs = _raw(tmp_path / "out.mcap")
    assert sum(m[0] == fx.TOPIC_SCENE for m in msgs) == res.steps


def test_a_killed_runs_last_incomplete_step_is_not_exported(tmp_path):
    """A file cut inside a chunk ends with a step whose truth and sensors were written but
    not its metrics: replay does not count it, and the export (which drew it and said one
    step more) no longer does either."""
    from ssa.io.writer import Recorder
    from ssa.replay import open_recording
    from ssa.scenario import load_scenario
    from ssa.sim.build import build_world
    from ssa.sim.loop import simulate

    world, run = build_world(load_scenario("sbss-paper").with_overrides(duration_s=3 * 3600.0), command_line="test")
    path = tmp_path / "run.mcap"
    rec = Recorder(path, run)  # the default flush: many steps a chunk, as `ssa-sim run` writes
    rec.close(outcomes=simulate(world, record=rec).outcomes)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    for frac in (0.5, 0.7):
        cut.write_bytes(data[: int(len(data) * frac)])
        res = fx.export_foxglove(cut, tmp_path / "out.mcap", overwrite=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with open_recording(cut) as r:
                assert res.truncated and res.steps == r.n_steps, (frac, res.steps, r.n_steps)
        _, msgs = _raw(tmp_path / "out.mcap")
        assert sum(m[0] == fx.TOPIC_SCENE for m in msgs) == res.steps


def test_bad_paths_are_input_errors_and_leave_nothing(recording, tmp_path):
    (tmp_path / "text.mcap").write_text("not mcap")
    cases = [
        (tmp_path / "missing.mcap", tmp_path / "o.mcap", "input"),
        (tmp_path / "text.mcap", tmp_path / "o.mcap", "input"),
        (recording, tmp_path / "o.json", "output"),
        (recording, tmp_path / "nodir" / "o.mcap", "output"),
        (recording, recording, "output"),
    ]
    (tmp_path / "alias.mcap").symlink_to(recording)
    cases.append((recording, tmp_path / "alias.mcap", "output"))
    for src, dst, field in cases:
        with pytest.raises(InputError, match=f"^{field}: "):
            fx.export_foxglove(src, dst)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alias.mcap", "text.mcap"]


def test_an_export_is_not_exported_again(exported, tmp_path):
    """Exporting an export would add a second set of every Foxglove channel."""
    _recording, out, _res = exported
    with pytest.raises(InputError, match=r"^input: .*fox.mcap' already has Foxglove scene topics .*export the "
                                         r"original recording"):
        fx.export_foxglove(out, tmp_path / "again.mcap")
    assert list(tmp_path.iterdir()) == []


def test_cli_export_foxglove(recording, tmp_path, capsys):
    out = tmp_path / "f.mcap"
    assert main(["export-foxglove", str(recording), str(out)]) == 0
    assert f"{_n_steps(recording)} steps" in capsys.readouterr().out and out.exists()
    assert main(["export-foxglove", str(tmp_path / "none.mcap"), str(tmp_path / "g.mcap")]) == 2
    err = capsys.readouterr().err
    assert "input:" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.mcap"]


def test_ellipse_axes_match_the_eigen_decomposition():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(200, 2, 2)) * rng.uniform(0.1, 1e3, size=(200, 1, 1))
    P = np.concatenate([A @ A.transpose(0, 2, 1), [np.diag([4.0, 1.0]), np.diag([1.0, 4.0]), np.eye(2) * 9.0]])
    d, ang = fx.ellipse_axes(P, 3.0)
    w, v = np.linalg.eigh(P)
    np.testing.assert_allclose(d, 6.0 * np.sqrt(w[:, ::-1]), rtol=1e-9)
    major = np.column_stack([np.cos(ang), np.sin(ang)])
    iso = np.isclose(w[:, 0], w[:, 1])
    # the major axis is the top eigenvector up to sign (any direction for a circle)
    np.testing.assert_allclose(np.abs(np.einsum("ti,ti->t", major, v[:, :, 1]))[~iso], 1.0, rtol=1e-9)
    assert d[-1].tolist() == [18.0, 18.0] and d[-3].tolist() == [12.0, 6.0] and ang[-3] == 0.0
    assert ang[-2] == pytest.approx(np.pi / 2)
