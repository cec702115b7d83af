"""Figures of a recorded run: architecture, cell series, uncertainty map, errors, metrics; with
tracking also track errors, NEES, custody and looks (``ssa.viz.tracking_figures``).

``*_figure(rec, ...)`` functions take a ``ssa.replay.Recording``, check the step / cell /
sensor asked for (``ValueError`` naming the parameter) and call the kernels of
``ssa.viz.figures``; ``render`` picks one by name (the CLI's entry point),
``save_figure`` writes it by extension and ``animate_map`` writes a map over the run as
.gif or .mp4. The palette (``ssa.viz.palette``), the drawing primitives
(``ssa.viz.drawing``) and the kernels are re-exported here, so ``ssa.viz.plots`` is the
one import for figures. Time axes are in hours for runs up to 72 h, days beyond.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ssa.errors import InputError
from ssa.viz.drawing import CellBounds, map_entropy, orbit_ellipse, rotate, state_names, time_axis
from ssa.viz.figures import cell_title, draw_architecture, draw_cell, draw_errors, draw_map, draw_metrics
from ssa.viz.palette import CLASS_COLOURS, EARTH_COLOUR, OKABE_ITO, SENSOR_COLOURS, STATE_COLOURS
from ssa.viz.tracking_figures import (
    TRACKING_FIGURES, custody_figure, looks_figure, nees_figure, tracks_figure,
)
from ssa.io.files import atomic_output

__all__ = [
    "OKABE_ITO", "SENSOR_COLOURS", "STATE_COLOURS", "CLASS_COLOURS", "EARTH_COLOUR", "FIGURES",
    "CellBounds", "time_axis", "map_entropy", "state_names", "orbit_ellipse",
    "draw_architecture", "draw_cell", "draw_map", "draw_errors", "draw_metrics",
    "architecture_figure", "cell_figure", "map_figure", "errors_figure", "metrics_figure",
    "tracks_figure", "nees_figure", "custody_figure", "looks_figure", "TRACKING_FIGURES", "track_estimates",
    "default_cell_states", "render", "figure_format", "save_figure", "SAVE_FORMATS", "animate_map",
    "animation_writer",
]

#: file formats save_figure writes (by extension)
SAVE_FORMATS = ("png", "svg", "pdf")


def _check_step(rec, step) -> int:
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)):
        raise ValueError(f"step: {step!r}; expected an integer step index")
    given, n = int(step), rec.n_steps
    if not -n <= given < n:
        where = f"steps 0..{n - 1} (or -{n}..-1 from the end)" if n else "no step"
        raise ValueError(f"step: {given} is out of range; the recording has {where}")
    return given + n if given < 0 else given


def _step_number(rec, index: int) -> int:
    """The recorded step number at position ``index`` (equal to it unless the file skips steps)."""
    steps = getattr(rec, "steps", None)
    return int(steps[index]) if steps is not None else int(index)


def _check_sensors(rec, sensor_ids) -> list[int]:
    known = [int(s) for s in rec.sensor_ids]
    if sensor_ids is None:
        return known
    if isinstance(sensor_ids, (int, np.integer)):
        sensor_ids = [sensor_ids]
    out = []
    for s in sensor_ids:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or int(s) not in known:
            raise ValueError(f"sensor: {s!r} is not in the recording; expected one of {known}")
        out.append(int(s))
    return out


def _check_cell(rec, cell) -> int:
    if isinstance(cell, bool) or not isinstance(cell, (int, np.integer)):
        raise ValueError(f"cell: {cell!r}; expected an integer cell index")
    if not 0 <= int(cell) < rec.n_cells:
        raise ValueError(f"cell: {cell!r} is out of range; the grid has cells 0..{rec.n_cells - 1}")
    return int(cell)


def _sensor_label(rec, sid: int) -> str:
    info = next((s for s in rec.sensors if int(s.id) == sid), None)
    return f"V{sid}" if info is None else f"V{sid} ({info.kind})"


def _scenario_name(rec) -> str:
    return str(rec.metadata.get("scenario_name", "")) if isinstance(rec.metadata, dict) else ""


def track_estimates(rec, step: int) -> dict | None:
    """The trackers' tracks at step position ``step`` for ``draw_architecture(estimates=...)``;
    None for a recording without tracking (or without a tracking message at that step)."""
    from ssa.replay.tracking import has_tracking, tracking_data

    if not has_tracking(rec):
        return None
    data = tracking_data(rec)
    hit = np.flatnonzero(data.truth_pos == step)
    if not hit.size:
        return None
    r = data.tracks
    idx = data.at(int(hit[0]))
    return {"track_ids": r.track_ids[idx], "sensor_ids": r.sensor_ids[idx], "r": r.state[idx, :2],
            "covariance": r.covariance[idx, :2, :2], "status": r.status[idx]}


def architecture_figure(rec, step: int = 0, *, frame: str = "fixed", tracks: bool = True, estimates: bool = True,
                        ax=None) -> Figure:
    """Architecture at ``step`` of a recording (Figure 5.11): grid, sensors, fields of regard, objects, tracks;
    with tracking (and ``estimates``), the trackers' tracks and their 3-sigma ellipses at the step."""
    step = _check_step(rec, step)
    truth = rec.truth_tracks()
    sens = rec.sensor_tracks()
    theta = np.asarray(rec.earth_angle(), dtype=float)
    view = rec.step_view(_step_number(rec, step))
    sids = [int(s) for s in rec.sensor_ids]
    kinds = {int(s.id): s.kind for s in rec.sensors}
    fors = [np.asarray(view.fields_of_regard.get(s, np.zeros(0, np.int64))) for s in sids]
    name = _scenario_name(rec)
    fname = "Earth-fixed" if frame == "fixed" else "inertial"
    title = (f"{name + ': ' if name else ''}architecture at step {_step_number(rec, step)}, "
             f"t = {rec.t_s[step] / 3600.0:.2f} h ({fname} frame)")
    return draw_architecture(
        CellBounds.from_recording(rec), earth_angle_rad=float(theta[step]),
        sensor_ids=sids, sensor_kinds=[kinds[s] for s in sids], sensor_r=np.asarray(sens.r)[:, step],
        fields_of_regard=fors, object_ids=list(truth.ids), object_labels=list(truth.labels),
        object_r=np.asarray(truth.r)[:, step],
        object_tracks=np.asarray(truth.r) if tracks else None,
        sensor_tracks=np.asarray(sens.r) if tracks else None,
        track_earth_angle_rad=theta, frame=frame, t_s=float(rec.t_s[step]), title=title,
        estimates=track_estimates(rec, step) if estimates else None, ax=ax)


def default_cell_states(rec, cell: int) -> list[int]:
    """The state to follow in a cell, as the seed does: the class of an object starting there, else 0 (empty)."""
    truth = rec.truth_tracks()
    cells0 = np.asarray(truth.cells)[:, 0] if len(truth.ids) else np.zeros(0, int)
    hit = np.flatnonzero(cells0 == cell)
    if hit.size:
        lab = int(np.asarray(truth.labels)[hit[0]])
        return [min(lab, rec.n_states - 1)]
    return [0]


def cell_figure(rec, cell: int, sensor_ids=None, *, states=None, ax=None) -> Figure:
    """P(X = k) and H over time in ``cell`` for the given sensors (Figures 5.12-5.15).

    sensor_ids: an id or a list; default: the sensors whose belief in the cell ever moved
    from its initial value (else the first sensor). states: the k to plot; default: every
    state, the one the seed plots (``default_cell_states``: the class of an object starting
    in the cell, else 0, empty) drawn thicker.
    """
    cell = _check_cell(rec, cell)
    chosen = None if sensor_ids is None else _check_sensors(rec, sensor_ids)
    series = rec.cell_series(cell) if chosen is None else rec.cell_series(cell, sensor_id=chosen)
    sids = [int(x) for x in series.sensor_ids]
    p, h = np.asarray(series.probabilities, dtype=float), np.asarray(series.entropy, dtype=float)
    if chosen is None:
        moved = np.flatnonzero(np.any(np.abs(p - p[:, :1]) > 1e-12, axis=(1, 2)))
        keep = moved if moved.size else np.arange(min(1, len(sids)))
        sids, p, h = [sids[k] for k in keep], p[keep], h[keep]
    highlight = default_cell_states(rec, cell)[0]
    states = list(range(rec.n_states)) if states is None else [int(k) for k in states]
    name = _scenario_name(rec)
    return draw_cell(series.t_s, p, h, sensor_labels=[_sensor_label(rec, s) for s in sids], cell=cell,
                     states=states, highlight=highlight if 0 <= highlight < rec.n_states else None,
                     title=(name + ": " if name else "") + cell_title(cell, states, rec.n_states), ax=ax)


def map_figure(rec, sensor_id: int | None = None, step: int = -1, *, decisions: bool = True, objects: bool = True,
               estimates: bool = True, ax=None) -> Figure:
    """Sensor ``sensor_id``'s uncertainty map after ``step`` (default: the last), with its decisions;
    with tracking (and ``estimates``), its own tracks and their 3-sigma ellipses."""
    step = _check_step(rec, step)
    sids = _check_sensors(rec, sensor_id)
    if not sids:
        raise ValueError("sensor: the recording has no sensors; a map is one sensor's belief")
    sid = sids[0]
    h = map_entropy(rec.belief(sid, _step_number(rec, step)))
    dc = dv = None
    if decisions:
        view = rec.step_view(_step_number(rec, step))
        dc, dv = view.decisions.get(sid, (np.zeros(0, np.int64), np.zeros(0, np.uint8)))
    orf = lab = None
    if objects and len(rec.object_ids):
        truth = rec.truth_tracks()
        theta = float(np.asarray(rec.earth_angle())[step])
        orf = rotate(np.asarray(truth.r)[:, step], -theta)
        lab = np.asarray(truth.labels)
    est = track_estimates(rec, step) if estimates else None
    if est is not None:
        mine = np.asarray(est["sensor_ids"]) == sid
        est = {k: np.asarray(v)[mine] for k, v in est.items()}
    name = _scenario_name(rec)
    return draw_map(CellBounds.from_recording(rec), h, n_states=rec.n_states, decided_cells=dc, decisions=dv,
                    object_r_fixed=orf, object_labels=lab, estimates=est,
                    earth_angle_rad=float(np.asarray(rec.earth_angle())[step]) if est is not None else 0.0,
                    title=(f"{name + ': ' if name else ''}uncertainty map of {_sensor_label(rec, sid)}, "
                           f"step {_step_number(rec, step)}, t = {rec.t_s[step] / 3600.0:.2f} h"), ax=ax)


def errors_figure(rec, sensor_ids=None, *, combine: bool = False, ax=None) -> Figure:
    """Missed / false / misclassified cells over time per sensor, or summed over sensors (combine=True)."""
    sids = _check_sensors(rec, sensor_ids)
    m = rec.metrics()
    cols = [list(map(int, m.sensor_ids)).index(s) for s in sids]
    arr = {k: np.asarray(m.arrays[k])[:, cols] for k in ("missed", "false", "misclassified")}
    labels = [_sensor_label(rec, s) for s in sids]
    if combine:
        arr = {k: v.sum(axis=1, keepdims=True) for k, v in arr.items()}
        labels = ["sum over " + ("all sensors" if sensor_ids is None else ", ".join(f"V{s}" for s in sids))]
    name = _scenario_name(rec)
    return draw_errors(m.t_s, arr["missed"], arr["false"], arr["misclassified"], sensor_labels=labels,
                       title=f"{name + ': ' if name else ''}wrong decisions over time", ax=ax)


def metrics_figure(rec, sensor_ids=None, *, ax=None) -> Figure:
    """J and c_obs over time per sensor."""
    sids = _check_sensors(rec, sensor_ids)
    m = rec.metrics()
    cols = [list(map(int, m.sensor_ids)).index(s) for s in sids]
    name = _scenario_name(rec)
    return draw_metrics(m.t_s, np.asarray(m.arrays["J"])[:, cols], np.asarray(m.arrays["c_obs"])[:, cols],
                        sensor_labels=[_sensor_label(rec, s) for s in sids],
                        title=f"{name + ': ' if name else ''}search cost and observation cost", ax=ax)


#: figure name -> wrapper over a Recording
FIGURES = {
    "architecture": architecture_figure,
    "cell": cell_figure,
    "map": map_figure,
    "errors": errors_figure,
    "metrics": metrics_figure,
    **TRACKING_FIGURES,
}


def render(rec, figure: str, *, step: int | None = None, cell: int | None = None, sensor: int | None = None,
           **kw) -> Figure:
    """One named figure of a recording; the CLI's entry point. Raises ValueError naming a bad argument."""
    if figure not in FIGURES:
        raise ValueError(f"figure: {figure!r}; expected one of {sorted(FIGURES)}")
    if not rec.n_steps:  # a file cut before its first complete step: no figure has anything to draw
        raise InputError(f"{rec.path}: the recording holds no complete step")
    if figure == "architecture":
        return architecture_figure(rec, 0 if step is None else step, **kw)
    if figure == "cell":
        if cell is None:
            raise ValueError("cell: required for the 'cell' figure (--cell C)")
        return cell_figure(rec, cell, sensor, **kw)
    if figure == "map":
        return map_figure(rec, sensor, -1 if step is None else step, **kw)
    if figure == "errors":
        return errors_figure(rec, sensor, **kw)
    if figure == "custody":
        return custody_figure(rec, **kw)
    if figure in TRACKING_FIGURES:
        return TRACKING_FIGURES[figure](rec, sensor, **kw)
    return metrics_figure(rec, sensor, **kw)


def figure_format(path) -> str:
    """The format save_figure writes to ``path`` ('png', 'svg' or 'pdf'); ValueError naming 'output' otherwise."""
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in SAVE_FORMATS:
        raise ValueError(f"output: {str(path)!r}; expected a file name ending in "
                         + ", ".join("." + f for f in SAVE_FORMATS))
    return ext


def save_figure(fig: Figure, path, *, dpi: int = 100) -> None:
    """Write ``fig`` to ``path`` (.png, .svg or .pdf, by extension), atomically: an existing
    file is replaced only by a complete one."""
    fmt = figure_format(path)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)


# ---------------------------------------------------------------------------------
# Animation (optional; needs a matplotlib movie writer)
# ---------------------------------------------------------------------------------


def animation_writer(path) -> str:
    """The matplotlib writer name for ``path``: 'ffmpeg' for .mp4, 'pillow' for .gif; ValueError if unavailable."""
    from matplotlib import animation

    ext = Path(path).suffix.lower()
    name = {".mp4": "ffmpeg", ".gif": "pillow"}.get(ext)
    if name is None:
        raise ValueError(f"output: {str(path)!r}; expected .mp4 (ffmpeg) or .gif (Pillow)")
    if not animation.writers.is_available(name):
        raise ValueError(f"output: {str(path)!r}: the {name!r} movie writer is not available here"
                         + ("; write a .gif instead" if name == "ffmpeg" else ""))
    return name


def animate_map(rec, sensor_id: int, path, *, steps=None, fps: int = 8, dpi: int = 80) -> int:
    """Write an animation of ``sensor_id``'s uncertainty map (mp4 via ffmpeg, gif via Pillow); returns frames.

    steps: the step indices to show (default: about 60 evenly spaced over the run).
    """
    from matplotlib import animation

    writer_name = animation_writer(path)
    sid = _check_sensors(rec, sensor_id)[0]
    if steps is None:
        steps = np.unique(np.linspace(0, rec.n_steps - 1, min(rec.n_steps, 60)).round().astype(int))
    steps = [_check_step(rec, int(s)) for s in steps]
    if not steps:
        raise ValueError("steps: empty; expected at least one step")
    bounds = CellBounds.from_recording(rec)
    fig = draw_map(bounds, np.zeros(bounds.n_cells), n_states=rec.n_states, title="")
    ax = fig.axes[0]
    pc = next(c for c in ax.collections if c.get_gid() == "cells")
    writer = animation.writers[writer_name](fps=fps)
    with atomic_output(path, keep_suffix=True) as tmp, writer.saving(fig, str(tmp), dpi=dpi):
        for s in steps:
            pc.set_array(map_entropy(rec.belief(sid, _step_number(rec, s))))
            ax.set_title(f"uncertainty map of {_sensor_label(rec, sid)}, t = {rec.t_s[s] / 3600.0:.2f} h")
            writer.grab_frame()
    return len(steps)
