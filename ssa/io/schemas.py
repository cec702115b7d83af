"""Protobuf message types of an ssa-sim recording, built at import time without protoc.

The schema is one table, :data:`SPEC`: message name -> fields ``(name, type, comment)``.
From it this module builds a ``FileDescriptorProto`` (package ``ssa_sim``, proto3), the
message classes (in a private ``DescriptorPool``, so nothing clashes with other protobuf
users in the process) and the serialised ``FileDescriptorSet`` that the recorder embeds
as each channel's schema. :func:`proto_text` renders the same table as ``.proto`` source
for the documentation and for readers in other languages.

Why descriptors built in Python rather than generated ``_pb2`` code: generated code pins
the protobuf runtime (protobuf >= 5 refuses gencode newer than the runtime, and old
gencode is deprecated by new runtimes), and needs protoc in the build. A descriptor is
plain data that every protobuf 4.x-7.x runtime accepts, and the schema the file carries
is byte-for-byte the one the writer used.

Bulk arrays are ``bytes`` fields holding packed little-endian arrays (dtype and shape in
the field comment): they cost one ``ndarray.tobytes()`` to write and one
``numpy.frombuffer`` to read, instead of a Python object per element.
"""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

PACKAGE = "ssa_sim"
FILE_NAME = "ssa_sim/recording.proto"

#: Field types: scalar names as in .proto; "optional T" is a proto3 optional scalar
#: (presence is recorded: unset means "never" / "unknown"); "repeated M" a list of M.
SPEC: dict[str, list[tuple[str, str, str]]] = {
    # --- written once -------------------------------------------------------------
    "Domain": [
        ("n_cells", "uint32", "N, number of cells"),
        ("n_states", "uint32", "K, states per cell: 2 (empty, object) or 3 (empty, F, G)"),
        ("n_rings", "uint32", "rings of the polar grid (cell = ring * n_sectors + sector); 0 if the cells do not form such a grid"),
        ("n_sectors", "uint32", "sectors per ring; 0 if the cells do not form a ring x sector grid"),
        ("r_inner_km", "bytes", "float64 (N,): inner radius of each cell [km], Earth-fixed frame"),
        ("r_outer_km", "bytes", "float64 (N,): outer radius of each cell [km]"),
        ("theta_start_rad", "bytes", "float64 (N,): fixed-frame polar angle where each cell starts [rad], counter-clockwise"),
        ("theta_end_rad", "bytes", "float64 (N,): fixed-frame polar angle where each cell ends [rad]"),
        ("prior", "bytes", "float64 (N, K) row-major: initial probabilities of every cell (the same for every sensor)"),
    ],
    "SensorConfig": [
        ("id", "int32", "sensor id (as in every per-step message)"),
        ("kind", "string", "'ground' or 'space'"),
        ("name", "string", "name given in the scenario"),
        ("max_range_km", "double", "field of regard: maximum range [km]"),
        ("max_half_angle_rad", "double", "field of regard: maximum look angle from the local vertical [rad]"),
        ("comm_range_km", "double", "communication region: maximum range [km]"),
        ("comm_half_angle_rad", "double", "communication region: maximum angle from the local vertical [rad]"),
        ("likelihood", "bytes", "float64 (K, K) row-major: likelihood[i, j] = P(Y = j | X = i)"),
        ("policy", "string", "decision policy, as named in the scenario"),
    ],
    "ObjectConfig": [
        ("id", "int32", "object id"),
        ("label", "uint32", "true class: 1 = F, 2 = G"),
        ("a_km", "double", "semi-major axis [km]"),
        ("e", "double", "eccentricity"),
        ("omega_rad", "double", "argument of periapsis in the inertial plane [rad]"),
        ("mean_anomaly_rad", "double", "mean anomaly at t = 0 [rad]"),
    ],
    "Config": [
        ("epoch_ns", "int64", "Unix time of t = 0 [ns, UTC]; every log_time is epoch_ns + round(t_s * 1e9)"),
        ("step_s", "double", "time step [s]"),
        ("n_steps", "uint32", "steps the run was set up for (a stopped run writes fewer)"),
        ("keyframe_every", "uint32", "a full belief map is written at step 0 and every keyframe_every steps"),
        ("n_states", "uint32", "K"),
        ("n_cells", "uint32", "N"),
        ("sensors", "repeated SensorConfig", "static description of every sensor"),
        ("objects", "repeated ObjectConfig", "static description of every object"),
    ],
    # --- written every step -------------------------------------------------------
    "ObjectState": [
        ("id", "int32", "object id"),
        ("label", "uint32", "true class: 1 = F, 2 = G"),
        ("x_km", "double", "inertial position x [km]"),
        ("y_km", "double", "inertial position y [km]"),
        ("vx_km_s", "double", "inertial velocity x [km/s]"),
        ("vy_km_s", "double", "inertial velocity y [km/s]"),
        ("cell", "int32", "cell holding the object (Earth-fixed grid); -1 outside the domain"),
    ],
    "Truth": [
        ("step", "uint32", "step index, from 0"),
        ("t_s", "double", "simulation time since the epoch [s]"),
        ("earth_angle_rad", "double", "Earth rotation angle theta_E(t) [rad]: fixed-frame angle = inertial angle - theta_E"),
        ("objects", "repeated ObjectState", "every object"),
        ("shared_cells", "uint32", "cells holding more than one object at this step"),
    ],
    "SensorState": [
        ("id", "int32", "sensor id"),
        ("kind", "string", "'ground' or 'space'"),
        ("x_km", "double", "inertial position x [km]"),
        ("y_km", "double", "inertial position y [km]"),
        ("vx_km_s", "double", "inertial velocity x [km/s]"),
        ("vy_km_s", "double", "inertial velocity y [km/s]"),
        ("field_of_regard", "bytes", "int32 (F,): cells in the field of regard at this step"),
        ("observed", "bytes", "int32 (M,): cells this sensor observed at this step (its own looks)"),
        ("values", "bytes", "uint8 (M,): observed state Y of each observed cell (0 empty, 1 F, 2 G)"),
    ],
    "Sensors": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("sensors", "repeated SensorState", "every sensor"),
    ],
    "Links": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("a", "bytes", "int32 (P,): first sensor id of each linked pair"),
        ("b", "bytes", "int32 (P,): second sensor id of each linked pair (a < b)"),
    ],
    "SensorBelief": [
        ("id", "int32", "sensor id"),
        ("changed_cells", "bytes", "int32 (M,): cells whose belief changed at this step (own and fused looks)"),
        ("changed_probabilities", "bytes", "float64 (M, K) row-major: their probabilities after this step"),
        ("probabilities", "bytes", "float64 (N, K) row-major: on keyframe steps the full map after this step "
         "(as on /ssa/belief_keyframe), else empty"),
    ],
    "Belief": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("keyframe", "bool", "true on keyframe steps: the full maps are in sensors[].probabilities and on /ssa/belief_keyframe"),
        ("n_states", "uint32", "K"),
        ("sensors", "repeated SensorBelief", "every sensor's changes"),
    ],
    "SensorMap": [
        ("id", "int32", "sensor id"),
        ("probabilities", "bytes", "float64 (N, K) row-major: the sensor's full belief map after this step"),
    ],
    "BeliefKeyframe": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("n_cells", "uint32", "N"),
        ("n_states", "uint32", "K"),
        ("sensors", "repeated SensorMap", "every sensor's map"),
    ],
    "SensorDecisions": [
        ("id", "int32", "sensor id"),
        ("cells", "bytes", "int32 (D,): every cell this sensor has currently decided"),
        ("decisions", "bytes", "uint8 (D,): the decision for each (0 empty, 1 F, 2 G; with K = 2: 0 empty, 1 object)"),
    ],
    "Decisions": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("sensors", "repeated SensorDecisions", "every sensor"),
    ],
    "SensorMetrics": [
        ("id", "int32", "sensor id"),
        ("J", "double", "uncertainty cost (5.17): sum of cell entropies / (N ln K), in [0, 1]"),
        ("c_obs", "double", "observation cost used for this step's choices"),
        ("n_obs_step", "uint32", "own observations taken at this step"),
        ("n_obs_total", "uint64", "own observations taken since the start"),
        ("n_fused_step", "uint32", "observations absorbed at this step (own and neighbours')"),
        ("n_decided", "uint32", "cells currently decided"),
        ("missed", "uint32", "cells decided empty that hold an object"),
        ("false_detections", "uint32", "cells decided to hold an object that are empty"),
        ("misclassified", "uint32", "cells holding an object decided as the wrong class"),
    ],
    "Metrics": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("sensors", "repeated SensorMetrics", "every sensor"),
        ("shared_cells", "uint32", "cells holding more than one object at this step"),
    ],
    # --- written once, at close ---------------------------------------------------
    "ObjectSummary": [
        ("id", "int32", "object id"),
        ("label", "uint32", "true class: 1 = F, 2 = G"),
        ("first_view_s", "optional double", "first time its cell was in some field of regard [s]; unset: never"),
        ("first_correct_s", "optional double", "first time some sensor decided its cell correctly [s]; unset: never"),
        ("first_correct_sensor", "optional int32", "the sensor that did; unset: none"),
    ],
    "Summary": [
        ("status", "string", "'completed', 'interrupted' or 'failed'"),
        ("steps_written", "uint32", "steps recorded"),
        ("last_step", "optional uint32", "index of the last recorded step; unset if none"),
        ("t_end_s", "optional double", "simulation time of the last recorded step [s]; unset if none"),
        ("objects", "repeated ObjectSummary", "per-object outcome"),
        ("summary_json", "string", "run summary from the simulation, JSON with sorted keys ('' if none)"),
    ],
}

#: Messages of search and track (``[tracking]``, docs/tracking.md), in a file of their own
#: (``ssa_sim/tracking.proto``) so that recordings without tracking keep their schema bytes.
TRACKING_SPEC: dict[str, list[tuple[str, str, str]]] = {
    "SensorMeasurements": [
        ("id", "int32", "sensor id of the taker"),
        ("x_km", "double", "inertial position x of the sensor when it measured [km]"),
        ("y_km", "double", "inertial position y [km]"),
        ("range_sigma_km", "double", "range noise sigma [km]; inf: angles only (range NaN)"),
        ("bearing_sigma_rad", "double", "bearing noise sigma [rad]"),
        ("kind", "bytes", "uint8 (M,): look that took it: 0 search look (a cell), 1 track look"),
        ("cells", "bytes", "int32 (M,): looked cell"),
        ("object_ids", "bytes", "int32 (M,): the true object measured (for evaluation; not used by the trackers)"),
        ("range_km", "bytes", "float64 (M,): measured range from the sensor [km]; NaN for angles only"),
        ("bearing_rad", "bytes", "float64 (M,): measured inertial bearing from the sensor [rad], in (-pi, pi]"),
    ],
    "Measurements": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("sensors", "repeated SensorMeasurements", "every sensor (its own measurements; neighbours receive them over /ssa/links)"),
    ],
    "SensorTracks": [
        ("id", "int32", "sensor id of the owner"),
        ("track_ids", "bytes", "int32 (T,): track ids, unique in the run"),
        ("object_ids", "bytes", "int32 (T,): true object of the track's last associated measurement, -1 none (evaluation)"),
        ("status", "bytes", "uint8 (T,): 0 tentative, 1 confirmed, 2 lost (dropped at the next step)"),
        ("state", "bytes", "float64 (T, 4) row-major: inertial x, y [km], vx, vy [km/s] after this step's update"),
        ("covariance", "bytes", "float64 (T, 4, 4) row-major: its error covariance [km^2, km^2/s, km^2/s^2]"),
        ("cells", "bytes", "int32 (T,): predicted cell at this step (Earth-fixed grid), -1 outside the domain"),
        ("n_search_looks", "uint32", "search looks (cells observed) at this step"),
        ("n_track_looks", "uint32", "track looks (measurements pointed at its tracks) at this step"),
        ("n_associated", "uint32", "measurements (own and neighbours') associated with its tracks at this step"),
    ],
    "Tracks": [
        ("step", "uint32", "step index"),
        ("t_s", "double", "simulation time [s]"),
        ("sensors", "repeated SensorTracks", "every sensor"),
        ("custody", "bytes", "uint8 (No,): 1 where some sensor's track holds the object within 3 sigma (objects in /ssa/config order)"),
    ],
}

#: Topic -> message type name (in :data:`SPEC`).
TOPICS: dict[str, str] = {
    "/ssa/domain": "Domain",
    "/ssa/config": "Config",
    "/ssa/truth": "Truth",
    "/ssa/sensors": "Sensors",
    "/ssa/links": "Links",
    "/ssa/belief": "Belief",
    "/ssa/belief_keyframe": "BeliefKeyframe",
    "/ssa/decisions": "Decisions",
    "/ssa/metrics": "Metrics",
    "/ssa/summary": "Summary",
}

#: Tracking topic -> message type name (in :data:`TRACKING_SPEC`); written only with tracking on.
TRACKING_TOPICS: dict[str, str] = {"/ssa/measurements": "Measurements", "/ssa/tracks": "Tracks"}

_ARRAY_DTYPES = {"float64": "<f8", "int32": "<i4", "uint8": "u1"}


def _bytes_dtypes() -> dict[tuple[str, str], str]:
    out = {}
    for msg_name, fields in {**SPEC, **TRACKING_SPEC}.items():
        for name, ftype, comment in fields:
            if ftype == "bytes":
                word = comment.split()[0]
                if word not in _ARRAY_DTYPES:
                    raise ValueError(f"SPEC[{msg_name!r}].{name}: comment must start with one of "
                                     f"{sorted(_ARRAY_DTYPES)}, got {word!r}")
                out[msg_name, name] = _ARRAY_DTYPES[word]
    return out


#: numpy dtype (little-endian) of every packed-array ``bytes`` field, by (message, field).
BYTES_DTYPES: dict[tuple[str, str], str] = _bytes_dtypes()

_F = descriptor_pb2.FieldDescriptorProto
_SCALARS = {
    "double": _F.TYPE_DOUBLE,
    "int32": _F.TYPE_INT32,
    "int64": _F.TYPE_INT64,
    "uint32": _F.TYPE_UINT32,
    "uint64": _F.TYPE_UINT64,
    "bool": _F.TYPE_BOOL,
    "string": _F.TYPE_STRING,
    "bytes": _F.TYPE_BYTES,
}


def _file_descriptor(spec: dict, file_name: str) -> descriptor_pb2.FileDescriptorProto:
    fdp = descriptor_pb2.FileDescriptorProto(name=file_name, package=PACKAGE, syntax="proto3")
    for msg_name, fields in spec.items():
        msg = fdp.message_type.add(name=msg_name)
        for number, (name, ftype, _comment) in enumerate(fields, start=1):
            words = ftype.split()
            if words[0] == "repeated":
                if words[1] not in spec:
                    raise ValueError(f"SPEC[{msg_name!r}].{name}: unknown message type {words[1]!r}")
                msg.field.add(name=name, number=number, label=_F.LABEL_REPEATED, type=_F.TYPE_MESSAGE,
                              type_name=f".{PACKAGE}.{words[1]}")
            elif words[0] == "optional":
                msg.oneof_decl.add(name=f"_{name}")
                msg.field.add(name=name, number=number, label=_F.LABEL_OPTIONAL, type=_SCALARS[words[1]],
                              proto3_optional=True, oneof_index=len(msg.oneof_decl) - 1)
            else:
                msg.field.add(name=name, number=number, label=_F.LABEL_OPTIONAL, type=_SCALARS[words[0]])
    return fdp


FILE_DESCRIPTOR = _file_descriptor(SPEC, FILE_NAME)
#: Serialised ``FileDescriptorSet`` holding :data:`FILE_DESCRIPTOR`: the schema data of
#: every channel (each channel's schema name picks its message type).
FILE_DESCRIPTOR_SET: bytes = descriptor_pb2.FileDescriptorSet(file=[FILE_DESCRIPTOR]).SerializeToString(
    deterministic=True)
TRACKING_FILE_DESCRIPTOR = _file_descriptor(TRACKING_SPEC, "ssa_sim/tracking.proto")
#: The schema data of the tracking channels.
TRACKING_FILE_DESCRIPTOR_SET: bytes = descriptor_pb2.FileDescriptorSet(
    file=[TRACKING_FILE_DESCRIPTOR]).SerializeToString(deterministic=True)

_POOL = descriptor_pool.DescriptorPool()
_POOL.Add(FILE_DESCRIPTOR)
_POOL.Add(TRACKING_FILE_DESCRIPTOR)
#: Message classes by short name, e.g. ``MESSAGES["Truth"]`` (tracking messages included).
MESSAGES = {name: message_factory.GetMessageClass(_POOL.FindMessageTypeByName(f"{PACKAGE}.{name}"))
            for name in {**SPEC, **TRACKING_SPEC}}


def full_name(name: str) -> str:
    """Fully qualified protobuf name of a message type in :data:`SPEC` (the schema name)."""
    if name not in SPEC and name not in TRACKING_SPEC:
        raise ValueError(f"name: unknown message type {name!r}; expected one of {sorted({**SPEC, **TRACKING_SPEC})}")
    return f"{PACKAGE}.{name}"


def proto_text(spec: dict | None = None) -> str:
    """The schema as ``.proto`` source (proto3), with every field's units and dtype
    (``spec``: :data:`SPEC` by default, or :data:`TRACKING_SPEC`)."""
    lines = ['syntax = "proto3";', "", f"package {PACKAGE};", ""]
    for msg_name, fields in (SPEC if spec is None else spec).items():
        lines.append(f"message {msg_name} {{")
        for number, (name, ftype, comment) in enumerate(fields, start=1):
            lines.append(f"  {ftype} {name} = {number};  // {comment}")
        lines.append("}")
        lines.append("")
    return "\n".join(lines)
