"""Export a recording with Foxglove scene topics, so Foxglove shows the run moving.

``export_foxglove(in_path, out_path)`` copies every record of an ssa-sim recording
(schemas, channels, messages byte for byte, metadata) and adds topics of
the published Foxglove schemas (``foxglove-schemas-protobuf``):

| topic | schema | when | content |
| --- | --- | --- | --- |
| ``/foxglove/tf`` | ``foxglove.FrameTransforms`` | every step | ``inertial`` -> ``earth_fixed``: rotation by theta_E about z |
| ``/foxglove/scene_static`` | ``foxglove.SceneUpdate`` | once, first step | Earth sphere and a meridian, the polar grid (``earth_fixed``); GEO circle, orbits of objects and space sensors (``inertial``) |
| ``/foxglove/scene`` | ``foxglove.SceneUpdate`` | every step (exactly one) | objects (spheres, F black, G vermillion), sensors (cubes: ground, spheres: space), labels, communication links (``inertial``) |
| ``/foxglove/scene``, with tracking | ``foxglove.SceneUpdate`` | every step | one entity ``tracks:<id>`` per sensor: its tracks (spheres in its colour, opaque when confirmed, faint when tentative; lost ones left out), labels ``T<track id>``; one entity ``ellipses:<id>``: their 3-sigma position ellipses, as flat translucent spheroids scaled and turned to the covariance (``inertial``; a spheroid is one primitive where a drawn outline took 48 points) |
| ``/foxglove/field_of_regard/<id>`` | ``foxglove.SceneUpdate`` | first step and whenever sensor ``<id>``'s field of regard changes | its cells as filled annular sectors (``earth_fixed``) |

Lengths are km (Foxglove's unit is nominally the metre; the scene is just drawn at
1 unit = 1 km). The plane of the run is z = 0. ``earth_fixed`` entities are
``frame_locked``, so they turn with the transform. A per-sensor topic for the field
of regard means a seek still shows every sensor's current region (Foxglove replays the
latest message of each topic), while constant regions (ground sensors) cost one
message. Entities never expire (lifetime 0); each update replaces the entity of the
same id.

Reading goes through the replay (``ssa.replay.open_recording``, the one bounded MCAP
reader ``ssa.io.mcap_reader``): a file that ``ssa-sim replay`` rejects is refused, any
damage found while copying is an ``InputError``, and the partial file of a killed run
exports the messages of its complete chunks.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orbits.constants import R_EARTH, R_GEO
from ssa.errors import InputError
from ssa.io.files import check_output_file
from ssa.io.mcap_records import starts_with_magic
from ssa.viz.palette import OKABE_ITO_RGB as _RGB, SCENE_CLASS_RGB as _CLASS_RGB, SENSOR_RGB as _SENSOR_RGB
from ssa.viz.scene_geometry import (cell_triangles, circle_points, ellipse_axes, grid_segments,
                                    quaternion_z)

__all__ = [
    "export_foxglove", "ExportResult", "TOPIC_TF", "TOPIC_SCENE", "TOPIC_STATIC", "TOPIC_FOR_PREFIX",
    "FRAME_INERTIAL", "FRAME_FIXED", "quaternion_z", "cell_triangles", "grid_segments", "circle_points",
    "ellipse_axes",
]

TOPIC_TF = "/foxglove/tf"
TOPIC_SCENE = "/foxglove/scene"
TOPIC_STATIC = "/foxglove/scene_static"
TOPIC_FOR_PREFIX = "/foxglove/field_of_regard/"
FRAME_INERTIAL = "inertial"
FRAME_FIXED = "earth_fixed"

def _pb():
    """The Foxglove message classes (imported on first use)."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    return SceneUpdate, FrameTransforms, LinePrimitive


def _colour(msg, rgb, a=1.0):
    msg.r, msg.g, msg.b, msg.a = float(rgb[0]), float(rgb[1]), float(rgb[2]), float(a)


def _points(prim, xy: np.ndarray, z: float = 0.0):
    add = prim.points.add
    for x, y in np.asarray(xy, dtype=float).reshape(-1, 2).tolist():
        add(x=x, y=y, z=z)


def _entity(update, ns: int, frame: str, eid: str, *, locked: bool):
    e = update.entities.add()
    e.timestamp.FromNanoseconds(int(ns))
    e.frame_id = frame
    e.id = eid
    e.frame_locked = locked
    return e


def _sphere(entity, xy, diameter, rgb, a=1.0):
    s = entity.spheres.add()
    s.pose.position.x, s.pose.position.y = float(xy[0]), float(xy[1])
    s.pose.orientation.w = 1.0
    s.size.x = s.size.y = s.size.z = float(diameter)
    _colour(s.color, rgb, a)
    return s


def _text(entity, xy, text, rgb=(0.1, 0.1, 0.1), size=14.0):
    t = entity.texts.add()
    t.pose.position.x, t.pose.position.y, t.pose.position.z = float(xy[0]), float(xy[1]), 1500.0
    t.pose.orientation.w = 1.0
    t.billboard = True
    t.scale_invariant = True
    t.font_size = size
    t.text = text
    _colour(t.color, rgb)


def _line(entity, kind, xy, rgb, thickness=2.0, a=1.0):
    ln = entity.lines.add()
    ln.type = kind
    ln.thickness = thickness
    ln.scale_invariant = True
    ln.pose.orientation.w = 1.0
    _points(ln, xy)
    _colour(ln.color, rgb, a)
    return ln


@dataclass
class _Static:
    """What the once-only topics say (decoded /ssa/domain and /ssa/config)."""

    r_inner: np.ndarray | None = None
    r_outer: np.ndarray | None = None
    theta_start: np.ndarray | None = None
    theta_end: np.ndarray | None = None
    sensor_ids: list = field(default_factory=list)


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote."""

    path: Path
    steps: int  # steps with a scene update
    copied_messages: int  # original messages copied
    foxglove_messages: dict  # topic -> messages written
    truncated: bool  # the input ended before its footer (a killed run)


class _SceneWriter:
    """Turns decoded per-step messages into Foxglove messages on an mcap writer."""

    def __init__(self, writer, static: _Static, max_step_rad: float):
        from mcap.well_known import MessageEncoding
        from mcap_protobuf.schema import register_schema

        self.SceneUpdate, self.FrameTransforms, self.L = _pb()
        self.w = writer
        self.static = static
        self.max_step_rad = max_step_rad
        self._schema = {}
        self._channels = {}
        self._register_schema = register_schema
        self._encoding = MessageEncoding.Protobuf
        self.counts: dict[str, int] = {}
        self.last_for: dict[int, np.ndarray] = {}
        self.steps = 0

    def _channel(self, topic, cls) -> int:
        if topic not in self._channels:
            name = cls.DESCRIPTOR.full_name
            if name not in self._schema:
                self._schema[name] = self._register_schema(self.w, cls)
            self._channels[topic] = self.w.register_channel(topic=topic, message_encoding=self._encoding,
                                                            schema_id=self._schema[name])
        return self._channels[topic]

    def _write(self, topic, msg, ns, seq):
        ch = self._channel(topic, type(msg))
        self.w.add_message(channel_id=ch, log_time=int(ns), data=msg.SerializeToString(), publish_time=int(ns),
                           sequence=int(seq))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _sensor_rgb(self, sid):
        idx = self.static.sensor_ids.index(sid) if sid in self.static.sensor_ids else sid
        return _SENSOR_RGB[idx % len(_SENSOR_RGB)]

    # -- once ------------------------------------------------------------------
    def write_static(self, ns, truth, sensors):
        from ssa.viz.drawing import orbit_ellipse

        st = self.static
        up = self.SceneUpdate()
        e = _entity(up, ns, FRAME_FIXED, "earth", locked=True)
        _sphere(e, (0.0, 0.0), 2.0 * R_EARTH, _RGB["green"], 0.9)
        _line(e, self.L.LINE_STRIP, [[0.0, 0.0], [1.15 * R_EARTH, 0.0]],
              (1.0, 1.0, 1.0), 2.0)  # the prime meridian shows the rotation
        e = _entity(up, ns, FRAME_INERTIAL, "geo", locked=False)
        _line(e, self.L.LINE_LOOP, circle_points(R_GEO), _RGB["green"], 1.5)
        if st.r_inner is not None:
            segs = grid_segments(st.r_inner, st.r_outer, st.theta_start, st.theta_end)
            e = _entity(up, ns, FRAME_FIXED, "grid", locked=True)
            _line(e, self.L.LINE_LIST, segs.reshape(-1, 2), (0.55,) * 3, 1.0, 0.8)
        # two-body orbits through the first step's states
        bodies = [(f"orbit:object:{o.id}", (o.x_km, o.y_km), (o.vx_km_s, o.vy_km_s),
                   _CLASS_RGB.get(o.label, (0.5,) * 3)) for o in truth.objects]
        bodies += [(f"orbit:sensor:{s.id}", (s.x_km, s.y_km), (s.vx_km_s, s.vy_km_s), self._sensor_rgb(s.id))
                   for s in sensors.sensors if s.kind == "space"]
        if bodies:
            curves = orbit_ellipse(np.array([b[1] for b in bodies]), np.array([b[2] for b in bodies]), n=361)
            for (eid, _r, _v, rgb), curve in zip(bodies, curves):
                if np.all(np.isfinite(curve)):
                    e = _entity(up, ns, FRAME_INERTIAL, eid, locked=False)
                    _line(e, self.L.LINE_STRIP, curve, rgb, 1.0, 0.6)
        self._write(TOPIC_STATIC, up, ns, 0)

    def write_tracks(self, up, ns, tracks) -> None:
        """One entity per sensor with its tracks at the step (``ssa.replay.tracking.message_tracks``;
        an empty entity clears the last step's)."""
        for sid, tid, status, state, cov in tracks:
            e = _entity(up, ns, FRAME_INERTIAL, f"tracks:{sid}", locked=False)
            el = _entity(up, ns, FRAME_INERTIAL, f"ellipses:{sid}", locked=False)
            keep = np.flatnonzero(status != 2)
            rgb = self._sensor_rgb(sid)
            diameters, angles = ellipse_axes(cov[keep, :2, :2], 3.0)
            for k, d, ang in zip(keep.tolist(), diameters, angles):
                _sphere(e, state[k, :2], 700.0, rgb, 0.95 if status[k] == 1 else 0.4)
                s = _sphere(el, state[k, :2], 1.0, rgb, 0.25)
                s.size.x, s.size.y, s.size.z = float(d[0]), float(d[1]), float(d[1])
                q = quaternion_z(ang)
                s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w = \
                    (float(v) for v in q)
                _text(e, state[k, :2], f"T{int(tid[k])}", rgb=rgb, size=11.0)

    # -- per step --------------------------------------------------------------
    def write_step(self, step, ns, truth, sensors, links, tracks=None):
        from ssa.io.writer import array

        if self.steps == 0:
            self.write_static(ns, truth, sensors)
        tf = self.FrameTransforms()
        t = tf.transforms.add()
        t.timestamp.FromNanoseconds(int(ns))
        t.parent_frame_id, t.child_frame_id = FRAME_INERTIAL, FRAME_FIXED
        q = quaternion_z(truth.earth_angle_rad)
        t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = (float(v) for v in q)
        self._write(TOPIC_TF, tf, ns, step)

        up = self.SceneUpdate()
        e = _entity(up, ns, FRAME_INERTIAL, "objects", locked=False)
        for o in truth.objects:
            _sphere(e, (o.x_km, o.y_km), 1400.0, _CLASS_RGB.get(o.label, (0.5,) * 3))
            _text(e, (o.x_km, o.y_km), f"O{o.id} ({'F' if o.label == 1 else 'G' if o.label == 2 else o.label})")
        e = _entity(up, ns, FRAME_INERTIAL, "sensors", locked=False)
        pos = {}
        for s in sensors.sensors:
            pos[s.id] = (s.x_km, s.y_km)
            rgb = self._sensor_rgb(s.id)
            if s.kind == "space":
                _sphere(e, pos[s.id], 1800.0, rgb)
            else:
                c = e.cubes.add()
                c.pose.position.x, c.pose.position.y = float(s.x_km), float(s.y_km)
                q = quaternion_z(math.atan2(s.y_km, s.x_km))
                o = c.pose.orientation
                o.x, o.y, o.z, o.w = (float(v) for v in q)
                c.size.x = c.size.y = c.size.z = 1200.0
                _colour(c.color, rgb)
            _text(e, pos[s.id], f"V{s.id}", rgb=(0.05, 0.05, 0.3))
        e = _entity(up, ns, FRAME_INERTIAL, "links", locked=False)
        if links is not None:
            a, b = array(links, "a"), array(links, "b")
            if a.size:
                seg = np.array([[pos[int(i)], pos[int(j)]] for i, j in zip(a, b) if int(i) in pos and int(j) in pos])
                if seg.size:
                    _line(e, self.L.LINE_LIST, seg.reshape(-1, 2), _RGB["sky"], 1.5, 0.9)
        if tracks is not None:
            self.write_tracks(up, ns, tracks)
        self._write(TOPIC_SCENE, up, ns, step)

        st = self.static
        for s in sensors.sensors:
            cells = np.sort(array(s, "field_of_regard"))
            prev = self.last_for.get(s.id)
            if prev is not None and np.array_equal(prev, cells):
                continue
            self.last_for[s.id] = cells
            up = self.SceneUpdate()
            e = _entity(up, ns, FRAME_FIXED, f"field_of_regard:{s.id}", locked=True)
            if cells.size and st.r_inner is not None:
                tri = e.triangles.add()
                tri.pose.orientation.w = 1.0
                _points(tri, cell_triangles(st.r_inner[cells], st.r_outer[cells], st.theta_start[cells],
                                            st.theta_end[cells], self.max_step_rad).reshape(-1, 2), z=-10.0)
                _colour(tri.color, self._sensor_rgb(s.id), 0.3)
            self._write(f"{TOPIC_FOR_PREFIX}{s.id}", up, ns, step)
        self.steps += 1


# ---------------------------------------------------------------------------------
# The export
# ---------------------------------------------------------------------------------


def _check_paths(in_path, out_path, overwrite: bool) -> tuple[Path, Path]:
    src, dst = Path(in_path), Path(out_path)
    if not src.is_file():
        raise InputError(f"input: {str(src)!r} does not exist or is not a file")
    if not starts_with_magic(src):
        raise InputError(f"input: {str(src)!r} is not an MCAP file (no MCAP magic at the start)")
    if dst.suffix != ".mcap":
        raise InputError(f"output: {str(dst)!r}: expected a file name ending in .mcap")
    check_output_file(dst, "output", writable=False, inputs=(src,), overwrite=overwrite)
    return src, dst


def _open_input(src: Path):
    """The input opened with :func:`ssa.replay.open_recording` (as ``ssa-sim replay`` opens it).

    A file the replay rejects (not an ssa-sim recording, damaged) is an ``InputError``
    naming ``input``; a truncated file (a killed run) opens without a warning: the
    export reports it in :attr:`ExportResult.truncated`.
    """
    import warnings

    from ssa.replay import RecordingError, RecordingWarning, open_recording

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RecordingWarning)
            rec = open_recording(src)
    except RecordingError as exc:
        raise InputError(f"input: {exc}") from None
    try:
        rec.summary()  # what ``ssa-sim replay`` reads: a file it rejects is not exported
    except RecordingError as exc:
        rec.close()
        raise InputError(f"input: {exc}") from None
    scene = sorted({ch.topic for ch in rec.channels.values() if ch.topic.startswith("/foxglove/")})
    if scene:
        rec.close()
        raise InputError(f"input: {str(src)!r} already has Foxglove scene topics ({', '.join(scene[:3])}"
                         f"{', ...' if len(scene) > 3 else ''}): it is an export; export the original recording")
    return rec


def _check_cells(cells: np.ndarray, n_cells: int, src: Path) -> np.ndarray:
    if cells.size and (cells.min() < 0 or cells.max() >= n_cells):
        raise InputError(f"input: {src}: damaged recording: a field of regard holds cells outside "
                         f"0..{n_cells - 1}")
    return cells


def export_foxglove(in_path, out_path, *, max_arc_step_deg: float = 5.0, overwrite: bool = False) -> ExportResult:
    """Copy recording ``in_path`` to ``out_path`` with the Foxglove topics added (see the module doc).

    Raises ``InputError`` for a missing / non-MCAP input, an input that is not an
    ssa-sim recording or is damaged (whatever ``ssa-sim replay`` rejects, and any damage
    found while copying), an output that is not a ``.mcap`` name in an existing
    directory, an existing output (unless ``overwrite``) or the input itself. The
    output is written to a hidden temporary file and renamed at the end; nothing is
    left behind on error.
    """
    from mcap.writer import Writer

    from ssa.replay import RecordingError
    from ssa.replay.tracking import has_tracking, message_tracks, tracking_data, tracks_channel_id
    from ssa.version import __version__

    if not max_arc_step_deg > 0:
        raise ValueError(f"max_arc_step_deg: {max_arc_step_deg!r}; expected > 0")
    src, dst = _check_paths(in_path, out_path, overwrite)
    rec = _open_input(src)
    if has_tracking(rec):  # every check ssa-sim replay makes of the tracking topics, before a byte is written
        try:
            tracking_data(rec)
        except RecordingError as exc:
            rec.close()
            raise InputError(f"input: {exc}") from None
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.partial")
    static = _Static(r_inner=rec.r_inner_km, r_outer=rec.r_outer_km, theta_start=rec.theta_start_rad,
                     theta_end=rec.theta_end_rad, sensor_ids=rec.sensor_ids.tolist())
    copied = 0
    pending: dict = {}
    pending_step = None
    try:
        with rec, open(tmp, "wb") as fout:
            w = Writer(fout)
            w.start(profile="", library=f"ssa-sim {__version__} (export-foxglove)")
            scene = _SceneWriter(w, static, math.radians(max_arc_step_deg))

            complete = set(rec.steps.tolist())  # steps in every per-step topic (a killed run's last may not be)

            def flush():
                nonlocal pending, pending_step
                if pending_step in complete and "truth" in pending and "sensors" in pending:
                    for s in pending["sensors"].sensors:
                        _check_cells(np.frombuffer(s.field_of_regard, "<i4"), rec.n_cells, src)
                    scene.write_step(pending_step, pending["ns"], pending["truth"], pending["sensors"],
                                     pending.get("links"), pending.get("tracks"))
                pending, pending_step = {}, None

            schema_map: dict[int, int] = {}
            channel_map: dict[int, int] = {}
            for cid, ch in sorted(rec.channels.items()):
                if ch.schema_id and ch.schema_id not in schema_map:
                    schema_map[ch.schema_id] = w.register_schema(ch.schema_name, ch.schema_encoding, ch.schema_data)
                channel_map[cid] = w.register_channel(ch.topic, ch.message_encoding, schema_map.get(ch.schema_id, 0),
                                                      ch.metadata)
            for name, values in rec.metadata_records.items():
                w.add_metadata(name, values)
            decode = ("/ssa/truth", "/ssa/sensors", "/ssa/links")
            tracks_channel = tracks_channel_id(rec)
            try:
                for ch, log_time, publish_time, seq, data, msg in rec.iter_records(decode):
                    w.add_message(channel_map[ch.id], log_time, data, publish_time, seq)
                    copied += 1
                    if ch.id == tracks_channel:  # written after the step's truth: it joins that step's scene
                        step_, tracks = message_tracks(rec, data)
                        if step_ == pending_step:
                            pending["tracks"] = tracks
                        continue
                    if msg is None:
                        continue
                    if msg.step != pending_step:
                        flush()
                        pending_step = int(msg.step)
                        pending["ns"] = log_time
                    pending[ch.topic.rsplit("/", 1)[-1]] = msg
                flush()
            except RecordingError as exc:
                raise InputError(f"input: {exc}") from None
            if scene.steps == 0:
                raise InputError(f"input: {str(src)!r} has no ssa-sim steps (/ssa/truth and /ssa/sensors)")
            w.add_metadata("ssa-sim-foxglove", {
                "source": src.name, "steps": str(scene.steps), "units": "km, rad; 1 scene unit = 1 km",
                "frames": f"{FRAME_INERTIAL} (root) -> {FRAME_FIXED} (rotation by the Earth angle about z)",
                "topics": ", ".join(sorted(scene.counts)), "input_truncated": str(rec.truncated).lower(),
            })
            w.finish()
            fout.flush()
            os.fsync(fout.fileno())
        os.replace(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return ExportResult(path=dst, steps=scene.steps, copied_messages=copied, foxglove_messages=dict(scene.counts),
                        truncated=rec.truncated)
