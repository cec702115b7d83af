"""Figure kernels: architecture, cell series, uncertainty map, wrong decisions, costs.

Each ``draw_*`` is a pure function of arrays (km, s, rad; positions inertial ``(..., 2)``;
cells index the Earth-fixed polar grid) returning a ``matplotlib.figure.Figure``; it
never touches pyplot's global state, so it works under any backend (Agg included) and in
threads. ``ssa.viz.plots`` draws them from a recording.

Readable by design: every line carries a label and each time-series figure a legend
entry for each of its lines; series that can coincide differ in colour, line style and
marker (``ssa.viz.palette.series_style``); counts have integer axes from 0; many
sensors get small multiples (one panel each) rather than one panel of overlapping steps.
Artists a test may look for carry a ``gid`` (``"grid"``, ``"for:<sensor id>"``,
``"sensor:<id>"``, ``"object:<id>"``, ``"track:object:<id>"``, ``"track:sensor:<id>"``,
``"estimate:<track id>"``, ``"ellipse:<track id>"`` (trackers' tracks),
``"cells"``, ``"decisions:<state>"``, ``"objects:<class>"``, ``"earth"``, ``"geo"``,
``"meridian"``, ``"H"``, ``"H_max"``, ``"<kind>:<series>"`` for wrong decisions).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from orbits.constants import R_GEO
from ssa.viz.drawing import (
    KM, CellBounds, check_series, count_axis, covariance_ellipse, draw_earth, draw_fields_of_regard, draw_geo,
    draw_grid, hide_unused, label_bottom, legend_outside, new_axes, one_axes, rotate, set_square_extent, state_names,
    time_axis,
)
from ssa.viz.palette import (
    CLASS_COLOURS, EARTH_COLOUR, ENTROPY_COLOUR, ERROR_COLOURS, LINE_STYLES, OKABE_ITO, STATE_COLOURS,
    sensor_colour, series_style,
)

__all__ = ["draw_architecture", "draw_cell", "draw_map", "draw_errors", "draw_metrics", "ERROR_KINDS"]

#: the kinds of wrong decision, in the order drawn, with their line styles
ERROR_KINDS = {"missed": "-", "false": "--", "misclassified": ":"}


def _frame_name(frame: str) -> str:
    return "Earth-fixed" if frame == "fixed" else "inertial"


def _tracks(tracks, n: int, th, name: str) -> np.ndarray:
    tr = np.asarray(tracks, dtype=float)
    if tr.ndim != 3 or tr.shape[0] != n or tr.shape[2] != 2 or (th is not None and tr.shape[1] != th.size):
        raise ValueError(f"{name}: shape {tr.shape}; expected ({n}, T, 2), T = len(track_earth_angle_rad)")
    return tr


def draw_architecture(bounds: CellBounds, *, earth_angle_rad: float,
                      sensor_ids, sensor_kinds, sensor_r, fields_of_regard,
                      object_ids, object_labels, object_r,
                      object_tracks=None, sensor_tracks=None, track_earth_angle_rad=None,
                      frame: str = "fixed", t_s: float | None = None, title: str | None = None,
                      estimates=None, ax=None) -> Figure:
    """The space system architecture at one instant (the seed's Figure 5.11).

    bounds: the polar grid (Earth-fixed). earth_angle_rad: theta_E at the instant [rad].
    sensor_r (S, 2), object_r (No, 2): inertial positions [km] at the instant.
    fields_of_regard: S arrays of cells. object_tracks (No, T, 2), sensor_tracks (S, T, 2):
    inertial positions over the run with track_earth_angle_rad (T,) (ground sensors'
    tracks are not drawn). frame: 'fixed' (Earth-fixed; the grid as it is) or
    'inertial' (the grid turned by theta_E). Distances are drawn in 1000 km.
    estimates: the trackers' tracks at the instant, a dict of ``track_ids`` (M,),
    ``sensor_ids`` (M,) owners, ``r`` (M, 2) inertial [km], ``covariance`` (M, 2, 2)
    position covariance [km^2] and ``status`` (M,) (0 tentative: hollow, 1 confirmed:
    filled; 2 lost: not drawn): a cross per track and its 3-sigma ellipse in the owner's
    colour (gids 'estimate:<track id>', 'ellipse:<track id>'). None (no tracking): nothing.
    """
    if frame not in ("fixed", "inertial"):
        raise ValueError(f"frame: {frame!r}; expected 'fixed' or 'inertial'")
    sensor_ids = [int(s) for s in sensor_ids]
    sensor_kinds = list(sensor_kinds)
    S = len(sensor_ids)
    sensor_r = np.asarray(sensor_r, dtype=float).reshape(-1, 2) if S else np.zeros((0, 2))
    if sensor_r.shape != (S, 2) or len(sensor_kinds) != S or len(fields_of_regard) != S:
        raise ValueError(f"sensor_r: shape {sensor_r.shape}, {len(sensor_kinds)} kinds, "
                         f"{len(fields_of_regard)} fields of regard; expected ({S}, 2) and {S} each")
    object_ids = [int(o) for o in object_ids]
    No = len(object_ids)
    object_r = np.asarray(object_r, dtype=float).reshape(-1, 2) if No else np.zeros((0, 2))
    object_labels = np.asarray(object_labels, dtype=int).reshape(-1)
    if object_r.shape != (No, 2) or object_labels.shape != (No,):
        raise ValueError(f"object_r: shape {object_r.shape} with {object_labels.size} labels; "
                         f"expected ({No}, 2) and {No}")
    fors = [bounds.check_cells(c, f"fields_of_regard[{i}]") for i, c in enumerate(fields_of_regard)]

    # to the drawing frame
    grid_rot = 0.0 if frame == "fixed" else float(earth_angle_rad)

    def to_frame(r, th):  # inertial (..., [T,] 2) -> drawing frame; th scalar or (T,)
        return rotate(r, -th) if frame == "fixed" else r

    sr = to_frame(sensor_r, earth_angle_rad) / KM
    orr = to_frame(object_r, earth_angle_rad) / KM

    fig, ax = one_axes(ax, (9.2, 6.4))
    draw_earth(ax, meridian_rad=grid_rot)  # the meridian shows the Earth's rotation in the inertial frame
    draw_grid(ax, bounds, grid_rot)
    draw_geo(ax)
    draw_fields_of_regard(ax, bounds, sensor_ids, fors, grid_rot)

    # tracks over the run
    drawn_tracks = {"object": False, "sensor": False}
    if object_tracks is not None or sensor_tracks is not None:
        th = None if track_earth_angle_rad is None else np.asarray(track_earth_angle_rad, dtype=float)
        if frame == "fixed" and th is None:
            raise ValueError("track_earth_angle_rad: needed to draw tracks in the Earth-fixed frame")
        if object_tracks is not None:
            tr = to_frame(_tracks(object_tracks, No, th, "object_tracks"), th) / KM
            for k, oid in enumerate(object_ids):
                ax.plot(tr[k, :, 0], tr[k, :, 1], color=CLASS_COLOURS.get(int(object_labels[k]), "0.3"),
                        lw=1.0, ls=":", alpha=0.75, gid=f"track:object:{oid}", zorder=3, label=f"track of O{oid}")
                drawn_tracks["object"] = True
        if sensor_tracks is not None:
            tr = to_frame(_tracks(sensor_tracks, S, th, "sensor_tracks"), th) / KM
            for i, sid in enumerate(sensor_ids):
                if sensor_kinds[i] == "space":
                    ax.plot(tr[i, :, 0], tr[i, :, 1], color=sensor_colour(i), lw=1.0, alpha=0.8,
                            gid=f"track:sensor:{sid}", zorder=3, label=f"track of V{sid}")
                    drawn_tracks["sensor"] = True

    est_owners = _draw_estimates(ax, estimates, sensor_ids, earth_angle_rad if frame == "fixed" else 0.0)
    fname = _frame_name(frame)
    set_square_extent(ax, max(float(bounds.r_outer.max()), R_GEO), fname)
    labels = _Labels(ax)
    for i, sid in enumerate(sensor_ids):
        marker = "*" if sensor_kinds[i] == "space" else "^"
        ax.plot(sr[i, 0], sr[i, 1], ls="none", marker=marker, ms=13 if marker == "*" else 9,
                mfc=sensor_colour(i), mec="black", mew=0.8, gid=f"sensor:{sid}", zorder=6,
                label=f"V{sid} ({sensor_kinds[i]} sensor)")
        labels.add(f"V{sid}", sr[i], (6, 5), always=True)
    for k, oid in enumerate(object_ids):
        ax.plot(orr[k, 0], orr[k, 1], ls="none", marker="D", ms=7,
                mfc=CLASS_COLOURS.get(int(object_labels[k]), "0.5"), mec="white", mew=0.7,
                gid=f"object:{oid}", zorder=5, label=f"O{oid}")
        labels.add(f"O{oid}", orr[k], (6, -10))
    when = "" if t_s is None else f" at t = {t_s / 3600.0:.2f} h"
    ax.set_title(title or f"Space system architecture{when} ({fname} frame)")
    handles = [
        Patch(facecolor=EARTH_COLOUR, label="Earth (white: meridian)"),
        Line2D([], [], color=EARTH_COLOUR, ls="--", label="GEO"),
        Line2D([], [], ls="none", marker="^", mfc="0.7", mec="black", ms=8, label="ground sensor"),
        Line2D([], [], ls="none", marker="*", mfc="0.7", mec="black", ms=11, label="space sensor"),
        Line2D([], [], ls="none", marker="D", mfc=CLASS_COLOURS[1], mec="white", ms=7, label="object, class F"),
        Line2D([], [], ls="none", marker="D", mfc=CLASS_COLOURS[2], mec="white", ms=7, label="object, class G"),
    ]
    if drawn_tracks["object"]:
        handles.append(Line2D([], [], color="0.3", ls=":", lw=1.0, label="object paths"))
    if drawn_tracks["sensor"]:  # each drawn in its sensor's colour; "track" is kept for the filter's tracks
        handles.append(Line2D([], [], color="0.3", lw=1.0, label="space sensor paths (sensor colour)"))
    handles += [Patch(facecolor=sensor_colour(i), alpha=0.28, label=f"field of regard V{sid}")
                for i, sid in enumerate(sensor_ids)]
    if est_owners:
        handles.append(Line2D([], [], ls="none", marker="X", mfc="0.7", mec="black", ms=7,
                              label="track (hollow: tentative)"))
        handles += [Line2D([], [], color=sensor_colour(i), lw=1.0, label=f"3\u03c3 ellipse, tracks of V{sid}")
                    for i, sid in enumerate(sensor_ids) if sid in est_owners]
    legend_outside(ax, handles=handles)
    skipped = labels.place()  # last: on the laid-out figure
    if skipped:
        ax.text(0.01, 0.01, f"{skipped} object labels left out where markers crowd", transform=ax.transAxes,
                fontsize=7.5, color="0.35", ha="left", va="bottom", gid="labels-left-out")
    return fig


class _Labels:
    """Marker labels that keep clear of each other: :meth:`add` collects them (sensors first,
    ``always`` drawn; then objects in order), :meth:`place` lays out the figure and draws
    each label whose text box (at its offset in points from its point) overlaps none drawn
    before it; it returns how many it left out."""

    def __init__(self, ax, fontsize: float = 8.5):
        self.ax, self.fontsize = ax, fontsize
        self.todo: list = []

    def add(self, text: str, xy, offset, always: bool = False) -> None:
        self.todo.append((text, np.asarray(xy, dtype=float), offset, always))

    def place(self) -> int:
        fig = self.ax.figure
        fig.draw_without_rendering()  # the layout moves the Axes: place on the final one
        scale = 72.0 / fig.dpi
        boxes: list[tuple[float, float, float, float]] = []  # drawn text boxes [points]
        skipped = 0
        fs = self.fontsize
        for text, xy, offset, always in self.todo:
            x, y = self.ax.transData.transform(xy) * scale
            x0, y0 = x + offset[0], y + offset[1]
            # the text's extent with a margin (DejaVu Sans: digits 0.64 em wide, "O" and "V" under 0.8 em)
            box = (x0 - 1.0, y0 - 0.3 * fs, x0 + 0.72 * fs * len(text) + 1.0, y0 + fs)
            if not always and any(b[0] < box[2] and box[0] < b[2] and b[1] < box[3] and box[1] < b[3] for b in boxes):
                skipped += 1
                continue
            boxes.append(box)
            self.ax.annotate(text, xy, xytext=offset, textcoords="offset points", fontsize=fs, zorder=7)
        return skipped


def _draw_estimates(ax, estimates, sensor_ids: list[int], rotation: float, colour: str | None = None) -> set[int]:
    """Tracks (crosses) and their 3-sigma position ellipses, turned by -rotation, in the owner's
    colour (or ``colour``); returns the owners drawn."""
    if estimates is None:
        return set()
    tid = np.asarray(estimates["track_ids"], dtype=np.int64).reshape(-1)
    M = tid.size
    owner = np.asarray(estimates["sensor_ids"], dtype=np.int64).reshape(-1)
    r = np.asarray(estimates["r"], dtype=float).reshape(-1, 2)
    P = np.asarray(estimates["covariance"], dtype=float).reshape(-1, 2, 2)
    status = np.asarray(estimates["status"], dtype=np.int64).reshape(-1)
    if owner.size != M or r.shape[0] != M or P.shape[0] != M or status.size != M:
        raise ValueError(f"estimates: {M} track ids, {owner.size} owners, {r.shape[0]} positions, "
                         f"{P.shape[0]} covariances, {status.size} statuses; expected one of each per track")
    keep = status != 2
    if not keep.any():
        return set()
    tid, owner, r, P, status = tid[keep], owner[keep], r[keep], P[keep], status[keep]
    rings = rotate(covariance_ellipse(r, P, 3.0), -rotation) / KM
    pts = rotate(r, -rotation) / KM
    for k in range(tid.size):
        i = sensor_ids.index(int(owner[k])) if int(owner[k]) in sensor_ids else 0
        col = colour or sensor_colour(i)
        ax.plot(rings[k, :, 0], rings[k, :, 1], color=col, lw=0.9, alpha=0.9, zorder=4,
                gid=f"ellipse:{tid[k]}", label=f"3\u03c3 ellipse of track {tid[k]} (V{owner[k]})")
        ax.plot(pts[k, 0], pts[k, 1], ls="none", marker="X", ms=6.5, mec=OKABE_ITO["black"] if colour else col, mew=1.0,
                mfc=col if status[k] == 1 else OKABE_ITO["black"] if colour else "white", zorder=5.5,
                gid=f"estimate:{tid[k]}",
                label=f"track {tid[k]} of V{owner[k]}")
    return {int(o) for o in owner}


def _state_label(k: int, names: Sequence[str]) -> str:
    return f"P(X = {k}: {names[k]})"


def cell_title(cell: int, states: Sequence[int], n_states: int) -> str:
    """What the cell figure shows: the probabilities plotted and the entropy; ValueError naming a bad state."""
    names = state_names(n_states)
    for k in states:
        if not 0 <= k < n_states:
            raise ValueError(f"states: {k!r}; expected a state in 0..{n_states - 1}")
    if len(states) == 1:
        what = _state_label(states[0], names)
    elif list(states) == list(range(n_states)):
        what = "P(X = k) of every state"
    else:
        what = ", ".join(_state_label(k, names) for k in states)
    return f"cell {cell}: {what} and entropy H"


def draw_cell(t_s, probabilities, entropy, *, sensor_labels: Sequence[str], cell: int,
              states: Sequence[int] | None = None, highlight: int | None = None, title: str | None = None,
              ax=None) -> Figure:
    """P(X = k) (top) and entropy H (bottom) of one cell over time, one column per sensor.

    The layout of the seed's Figures 5.12-5.15. t_s (T,) [s]; probabilities (S', T, K);
    entropy (S', T) [nats]; sensor_labels: S' names; states: which k to plot (default all);
    highlight: a state drawn thicker (the class of the object in the cell). The bottom
    panels also draw the largest entropy, ln K. ax: optionally a 2 x S' array of Axes.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    p = np.asarray(probabilities, dtype=float)
    h = np.asarray(entropy, dtype=float)
    if p.ndim != 3 or p.shape[1] != t.size or h.shape != p.shape[:2] or len(sensor_labels) != p.shape[0]:
        raise ValueError(f"probabilities: shape {p.shape}, entropy {h.shape}, {len(sensor_labels)} labels, "
                         f"{t.size} times; expected (S, T, K), (S, T), S and T")
    S, _, K = p.shape
    names = state_names(K)
    states = list(range(K)) if states is None else [int(k) for k in states]
    default_title = cell_title(cell, states, K)  # checks the states
    if highlight is not None and not 0 <= highlight < K:
        raise ValueError(f"highlight: {highlight!r}; expected a state in 0..{K - 1}")
    x, xlabel = time_axis(t)
    fig, axes = new_axes(ax, (2, S), (3.8 * S + 1.6, 5.4))
    hmax = math.log(K)
    for j in range(S):
        top, bot = axes[0, j], axes[1, j]
        for k in states:
            bold = len(states) == 1 or highlight == k  # solid and thick; the others dashed or dotted
            ls = "-" if bold else LINE_STYLES[k % len(LINE_STYLES)] if highlight is None else \
                LINE_STYLES[1 + k % (len(LINE_STYLES) - 1)]
            top.plot(x, p[j, :, k], color=STATE_COLOURS[k], lw=2.2 if bold else 1.3, ls=ls,
                     label=_state_label(k, names), gid=f"P:{k}")
        top.set_ylim(-0.03, 1.03)
        top.set_ylabel("probability")
        top.set_title(f"{sensor_labels[j]}, cell {cell}", fontsize=10)
        top.grid(alpha=0.3)
        bot.plot(x, h[j], color=ENTROPY_COLOUR, lw=1.6, label="entropy H", gid="H")
        bot.axhline(hmax, color="0.4", lw=0.9, ls=":", label=f"largest H = ln {K} = {hmax:.2f}", gid="H_max")
        bot.set_ylim(-0.03 * hmax, 1.08 * hmax)
        bot.set_ylabel("uncertainty H [nats]")
        bot.set_xlabel(xlabel)
        bot.grid(alpha=0.3)
    legend_outside(axes[0, S - 1])
    legend_outside(axes[1, S - 1])
    fig.suptitle(title or default_title)
    return fig


def draw_map(bounds: CellBounds, entropy, *, n_states: int, decided_cells=None, decisions=None,
             object_r_fixed=None, object_labels=None, estimates=None, earth_angle_rad: float = 0.0,
             title: str | None = None, ax=None) -> Figure:
    """One sensor's uncertainty map: entropy per cell [nats] on the Earth-fixed polar grid.

    entropy (N,); decided_cells (D,) with decisions (D,) (0 empty, 1 F, 2 G) drawn as
    markers at mid-cell; object_r_fixed (No, 2) Earth-fixed [km] with object_labels (No,)
    as diamond outlines. Colour scale 0 .. ln K. estimates: the sensor's tracks as for
    :func:`draw_architecture` (inertial, turned into the Earth-fixed frame by
    ``earth_angle_rad``), white crosses (black-filled: tentative) and 3-sigma ellipses.
    """
    hmap = np.asarray(entropy, dtype=float).reshape(-1)
    if hmap.size != bounds.n_cells:
        raise ValueError(f"entropy: {hmap.size} values; expected one per cell ({bounds.n_cells})")
    names = state_names(n_states)
    fig, ax = one_axes(ax, (7.6, 6.4))
    draw_earth(ax)
    pc = PatchCollection(bounds.wedges(scale=KM), cmap="viridis", edgecolor="0.85", linewidth=0.4,
                         gid="cells", zorder=2)
    pc.set_array(hmap)
    pc.set_clim(0.0, math.log(n_states))
    ax.add_collection(pc)
    fig.colorbar(pc, ax=ax, label="uncertainty H [nats]", shrink=0.85)
    handles = []
    if decided_cells is not None:
        dc = bounds.check_cells(decided_cells, "decided_cells")
        dv = np.asarray(decisions, dtype=int).reshape(-1)
        if dv.shape != dc.shape:
            raise ValueError(f"decisions: {dv.size} values; expected one per decided cell ({dc.size})")
        mid = bounds.midpoints()[dc] / KM
        styles = {0: dict(marker="o", mfc="none", mec="white", ms=5),
                  1: dict(marker="D", mfc=CLASS_COLOURS[1], mec="white", ms=6),
                  2: dict(marker="D", mfc=CLASS_COLOURS[2], mec="white", ms=6)}
        if n_states == 2:
            styles[1] = dict(marker="D", mfc=OKABE_ITO["black"], mec="white", ms=6)
        for k in range(n_states):
            sel = dv == k
            if np.any(sel):
                ax.plot(mid[sel, 0], mid[sel, 1], ls="none", mew=0.9, gid=f"decisions:{k}", zorder=5,
                        label=f"decided {names[k]}", **styles[k])
            handles.append(Line2D([], [], ls="none", mew=0.9, label=f"decided {names[k]}",
                                  **{**styles[k], "mec": "0.3" if k == 0 else "white"}))
    if object_r_fixed is not None:
        orr = np.asarray(object_r_fixed, dtype=float).reshape(-1, 2) / KM
        labels = np.asarray(object_labels, dtype=int).reshape(-1)
        if labels.size != orr.shape[0]:
            raise ValueError(f"object_labels: {labels.size} labels; expected {orr.shape[0]}")
        for lab in np.unique(labels):
            sel = labels == lab
            style = dict(ls="none", marker="D", mfc="none", mew=1.4,
                         mec=OKABE_ITO["orange"] if lab == 1 else OKABE_ITO["sky"],
                         label=f"true object, {'class ' + names[lab] if n_states == 3 else 'object'}")
            ax.plot(orr[sel, 0], orr[sel, 1], ms=10, gid=f"objects:{lab}", zorder=6, **style)
            handles.append(Line2D([], [], ms=9, **style))
    if estimates is not None and len(estimates["track_ids"]):
        owners = sorted({int(o) for o in np.asarray(estimates["sensor_ids"]).reshape(-1)})
        if _draw_estimates(ax, estimates, owners, float(earth_angle_rad), colour=OKABE_ITO["yellow"]):
            handles += [Line2D([], [], ls="none", marker="X", mfc=OKABE_ITO["yellow"], mec=OKABE_ITO["black"], ms=7,
                               label="track (black: tentative)"),
                        Line2D([], [], color=OKABE_ITO["yellow"], lw=1.2, label="3\u03c3 position ellipse")]
    set_square_extent(ax, float(bounds.r_outer.max()), "Earth-fixed")
    ax.set_title(title or "Uncertainty map")
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=7.5, framealpha=0.8, facecolor="0.92")
    return fig


def _need_sensors(S: int) -> None:
    if S == 0:
        raise ValueError("sensor_labels: no sensors; a figure of per-sensor series needs at least one")


def draw_errors(t_s, missed, false, misclassified, *, sensor_labels: Sequence[str],
                title: str | None = None, ax=None) -> Figure:
    """Wrong decisions over time (the seed's Figure 5.4), one panel per series (small multiples).

    t_s (T,) [s]; missed, false, misclassified (T, S) counts of cells per sensor map (pass
    sums with one label for all sensors together). Each panel draws missed (solid), false
    (dashed) and misclassified (dotted) detections on a shared integer axis from 0; a kind
    that is zero throughout in every panel is not drawn but named in the title, so no
    line hides on the axis. Past six series the panels fill two columns. ax: optionally
    the Axes of that layout (S of them, or rows x 2 past six).
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    arrays = {k: np.asarray(v, dtype=float) for k, v in
              (("missed", missed), ("false", false), ("misclassified", misclassified))}
    _, S = check_series(t, arrays, sensor_labels)
    x, xlabel = time_axis(t)
    _need_sensors(S)
    ncols = 1 if S <= 6 else 2  # small multiples: one panel per series, in two columns past six
    nrows = -(-S // ncols)
    fig, axes = new_axes(ax, (nrows, ncols), (9.0 * (1 + 0.6 * (ncols - 1)), 1.2 + 1.55 * nrows if S > 1 else 4.2),
                         sharey=True)
    never = [k for k in ERROR_KINDS if not np.any(np.nan_to_num(arrays[k]) != 0)]
    shown = [k for k in ERROR_KINDS if k not in never] or ["missed", "false"]  # nothing wrong: zero lines
    peak = max((float(np.nanmax(arrays[k], initial=0)) for k in shown), default=0.0)
    for i, lab in enumerate(sensor_labels):
        a = axes[i % nrows, i // nrows]
        for k in shown:
            a.plot(x, arrays[k][:, i], drawstyle="steps-post", lw=1.3, ls=ERROR_KINDS[k], color=ERROR_COLOURS[k],
                   label=k, gid=f"{k}:{lab}")
        a.set_ylabel("cells")
        a.set_title(lab, fontsize=9.5, loc="left")
        count_axis(a, peak)
        a.grid(alpha=0.3)
        label_bottom(a, i, S, nrows, xlabel)
    hide_unused(axes, S, nrows, ncols)
    legend_outside(axes[0, ncols - 1])
    head = title or "Wrong decisions over time"
    if never:
        kinds = ", ".join(never[:-1]) + " or " + never[-1] if len(never) > 1 else never[0]
        head += f"\nno {kinds} cells at any step"
    fig.suptitle(head, fontsize=11)
    return fig


def draw_metrics(t_s, J, c_obs, *, sensor_labels: Sequence[str], title: str | None = None, ax=None) -> Figure:
    """Uncertainty cost J (5.17) and observation cost c_obs (5.7) over time, one line per sensor.

    t_s (T,) [s]; J, c_obs (T, S), dimensionless. Sensors differ in colour, line style and
    marker, so equal costs still show each sensor. ax: optionally 2 Axes.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    arrays = {"J": np.asarray(J, dtype=float), "c_obs": np.asarray(c_obs, dtype=float)}
    _, S = check_series(t, arrays, sensor_labels)
    _need_sensors(S)
    x, xlabel = time_axis(t)
    fig, axes = new_axes(ax, (2, 1), (8.4, 5.8))
    top, bot = axes[0, 0], axes[1, 0]
    for i, lab in enumerate(sensor_labels):
        style = series_style(i, S, t.size)
        top.plot(x, arrays["J"][:, i], lw=1.4, label=lab, **style)
        bot.plot(x, arrays["c_obs"][:, i], lw=1.4, label=lab, **style)
    top.set_ylabel("uncertainty cost J")
    top.set_ylim(-0.02, 1.02)
    top.set_title("(a) uncertainty cost J (fraction of ln K per cell)", fontsize=10)
    bot.set_ylabel("observation cost c_obs")
    bot.set_ylim(bottom=0)
    bot.set_title("(b) observation cost c_obs = gamma J", fontsize=10)
    bot.set_xlabel(xlabel)
    for a in (top, bot):
        a.grid(alpha=0.3)
        legend_outside(a)
    fig.suptitle(title or "Search cost and observation cost")
    return fig
