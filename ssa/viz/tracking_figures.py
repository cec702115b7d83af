"""Figures of search and track: track errors, NEES, custody, looks (docs/figures.md).

``draw_*`` kernels are pure functions of arrays returning a ``matplotlib.figure.Figure``
(no pyplot state); the ``*_figure(rec, ...)`` wrappers read a recording through
``ssa.replay.tracking`` and raise ``ssa.errors.InputError`` naming the file when it has
no tracking topics. As in ``ssa.viz.figures``: every line and area is labelled and in a
legend, counts have integer axes from 0, several tracks or sensors get one panel each.
Artists carry gids: ``"ex:<track>"``, ``"ey:<track>"``, ``"bx:<track>"``, ``"by:<track>"``,
``"nees"``, ``"band"``, ``"expected"``, ``"n_confirmed"``, ``"custody:<group>"``,
``"search:<sensor label>"``, ``"track:<sensor label>"``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ssa.viz.drawing import count_axis, hide_unused, label_bottom, legend_outside, new_axes, time_axis
from ssa.viz.palette import OKABE_ITO

__all__ = ["draw_track_errors", "draw_nees", "draw_custody", "draw_looks", "CUSTODY_STATES", "pick_tracks",
           "tracks_figure", "nees_figure", "custody_figure", "looks_figure", "TRACKING_FIGURES"]

#: raster codes of the custody figure and their colours
CUSTODY_STATES = {0: ("no track yet", "#FFFFFF"), 1: ("no track (custody lost)", OKABE_ITO["vermillion"]),
                  2: ("tracked, outside 3\u03c3", OKABE_ITO["orange"]), 3: ("in custody (within 3\u03c3)",
                                                                         OKABE_ITO["blue"])}
_AXIS_COLOURS = (OKABE_ITO["blue"], OKABE_ITO["vermillion"])


def _legend_of_all(fig, ax, x: float = 1.01) -> None:
    """One legend (right of ``ax``, its left edge at ``x`` in axes units) with every distinct
    labelled artist of the figure's panels."""
    seen: dict[str, object] = {}
    for a in fig.axes:
        for h, lab in zip(*a.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    legend_outside(ax, handles=list(seen.values()), labels=list(seen), bbox_to_anchor=(x, 1.0))


def _grid(n: int) -> tuple[int, int]:
    ncols = 1 if n <= 3 else 2
    return -(-n // ncols), ncols


def draw_track_errors(panels: Sequence[dict], *, title: str | None = None, ax=None) -> Figure:
    """Position error of a few tracks with their 3-sigma bounds, one panel per track.

    panels: dicts with ``label`` (panel title), ``track_id``, ``t_s`` (T',) [s], ``error``
    (T', 2) estimate - truth along inertial x and y [km], ``bound`` (T', 2) 3-sigma along x
    and y [km] and optionally ``confirmed_s`` (when the track was confirmed). x is blue,
    y vermillion; errors solid, +-3 sigma dashed and shaded.
    """
    if not panels:
        raise ValueError("panels: none; the figure needs at least one track")
    n = len(panels)
    nrows, ncols = _grid(n)
    tmax = max(float(np.max(p["t_s"], initial=0.0)) for p in panels)
    _, xlabel = time_axis([tmax])
    scale = 3600.0 if xlabel == "time [h]" else 86400.0
    fig, axes = new_axes(ax, (nrows, ncols), (6.4 * ncols + 2.0, 1.0 + 2.3 * nrows))
    for k, p in enumerate(panels):
        a = axes[k % nrows, k // nrows]
        t = np.asarray(p["t_s"], dtype=float) / scale
        e, b = np.asarray(p["error"], dtype=float), np.asarray(p["bound"], dtype=float)
        tid = p["track_id"]
        for j, (name, col) in enumerate(zip("xy", _AXIS_COLOURS)):
            a.plot(t, e[:, j], color=col, lw=1.3, ls="-", label=f"error along {name}", gid=f"e{name}:{tid}")
            # +3 sigma and -3 sigma as one line (a NaN between them): one legend entry
            a.plot(np.concatenate([t, [np.nan], t]), np.concatenate([b[:, j], [np.nan], -b[:, j]]), color=col,
                   lw=1.0, ls="--", label=f"\u00b13\u03c3 along {name}", gid=f"b{name}:{tid}")
            a.fill_between(t, -b[:, j], b[:, j], color=col, alpha=0.10, lw=0, label=f"_3\u03c3 region {name}")
        if p.get("confirmed_s") is not None and np.isfinite(p["confirmed_s"]):
            a.axvline(p["confirmed_s"] / scale, color=OKABE_ITO["black"], lw=0.9, ls=":", label="confirmed",
                      gid=f"confirmed:{tid}")
        finite = np.concatenate([np.abs(e[np.isfinite(e)]), [0.0]])
        bfin = b[np.isfinite(b)]
        lim = max(float(finite.max()), float(np.percentile(bfin, 75)) if bfin.size else 0.0, 1e-3) * 1.25
        a.set_ylim(-lim, lim)
        a.set_ylabel("position error [km]")
        a.set_title(p["label"], fontsize=9.5, loc="left")
        a.grid(alpha=0.3)
        label_bottom(a, k, n, nrows, xlabel)
    hide_unused(axes, n, nrows, ncols)
    _legend_of_all(fig, axes[0, ncols - 1])
    fig.suptitle(title or "Track position error with 3\u03c3 bounds (inertial x, y)", fontsize=11)
    return fig


def draw_nees(t_s, mean_nees, band, n_tracks, *, dof: int = 4, title: str | None = None, ax=None) -> Figure:
    """Mean NEES of the confirmed tracks over time with its chi-square band (top, log scale)
    and the number of tracks averaged (bottom). t_s (T,) [s]; mean_nees (T,) (NaN: no
    track); band (T, 2) lower and upper bound; n_tracks (T,). ax: optionally 2 Axes."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    m = np.asarray(mean_nees, dtype=float).reshape(-1)
    bd = np.asarray(band, dtype=float).reshape(-1, 2)
    n = np.asarray(n_tracks, dtype=float).reshape(-1)
    if not (m.size == bd.shape[0] == n.size == t.size):
        raise ValueError(f"mean_nees: {m.size}, band {bd.shape}, n_tracks {n.size} for {t.size} times; expected T each")
    x, xlabel = time_axis(t)
    fig, axes = new_axes(ax, (2, 1), (8.6, 5.8))
    top, bot = axes[0, 0], axes[1, 0]
    from matplotlib.colors import to_rgba

    # edged: the band of a mean of many tracks is narrow on a log axis
    top.fill_between(x, bd[:, 0], bd[:, 1], facecolor=to_rgba(OKABE_ITO["sky"], 0.35), edgecolor=OKABE_ITO["sky"],
                     lw=0.8, step="mid", label="95 % chi-square band of the mean", gid="band")
    top.axhline(dof, color=OKABE_ITO["black"], lw=0.9, ls=":", label=f"expected value ({dof} dof)", gid="expected")
    top.plot(x, m, color=OKABE_ITO["blue"], lw=1.3, marker="o", ms=2.5, label="mean NEES, confirmed tracks",
             gid="nees")
    pos = m[np.isfinite(m) & (m > 0)]
    top.set_yscale("log")
    if pos.size:
        lo = min(float(pos.min()), float(np.nanmin(bd[:, 0], initial=dof)))
        hi = max(float(pos.max()), float(np.nanmax(bd[:, 1], initial=dof)))
        top.set_ylim(lo / 1.5, hi * 1.5)
    top.set_ylabel("mean NEES (log scale)")
    has = np.isfinite(m) & np.isfinite(bd).all(axis=1)
    inside = f"; inside the band at {100 * np.mean((m[has] >= bd[has, 0]) & (m[has] <= bd[has, 1])):.0f} % of the steps" \
        if has.any() else ""
    top.set_title(f"(a) mean NEES of the confirmed tracks (4-state: x, y, vx, vy){inside}", fontsize=10)
    bot.plot(x, n, color=OKABE_ITO["orange"], lw=1.3, drawstyle="steps-post", label="confirmed tracks averaged",
             gid="n_confirmed")
    count_axis(bot, float(np.nanmax(n, initial=0.0)))
    bot.set_ylabel("tracks")
    bot.set_xlabel(xlabel)
    bot.set_title("(b) tracks in the mean", fontsize=10)
    for a in (top, bot):
        a.grid(alpha=0.3)
        legend_outside(a)
    fig.suptitle(title or "Filter consistency: NEES against the truth")
    return fig


def custody_codes(in_custody, tracked, first_pos) -> np.ndarray:
    """(T, No) raster codes of :data:`CUSTODY_STATES` from custody, live tracks and the first track step."""
    c = np.asarray(in_custody, dtype=bool)
    T = c.shape[0]
    since = np.arange(T)[:, None] >= np.asarray(first_pos)[None, :]
    return np.where(c, 3, np.where(np.asarray(tracked, dtype=bool), 2, np.where(since, 1, 0))).astype(np.int8)


def draw_custody(t_s, codes, *, object_labels: Sequence[str], geo, title: str | None = None) -> Figure:
    """Custody raster: one row per object, time across; off-GEO objects above, GEO below.

    codes (T, No) of :data:`CUSTODY_STATES`; object_labels: a row label per object (e.g.
    'O102  83 %'); geo (No,) bool groups the rows.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    c = np.asarray(codes)
    geo = np.asarray(geo, dtype=bool).reshape(-1)
    if c.ndim != 2 or c.shape[0] != t.size or c.shape[1] != geo.size or len(object_labels) != geo.size:
        raise ValueError(f"codes: shape {c.shape}, {geo.size} geo flags, {len(object_labels)} labels, {t.size} times;"
                         " expected (T, No), No, No and T")
    groups = [(name, np.flatnonzero(sel)) for name, sel in (("off-GEO", ~geo), ("GEO", geo)) if sel.any()]
    if not groups:
        raise ValueError("codes: no objects; the custody figure needs at least one")
    x, xlabel = time_axis(t)
    dx = float(np.median(np.diff(x))) if x.size > 1 else 1.0
    extent_x = (x[0] - dx / 2, x[-1] + dx / 2) if x.size else (0.0, 1.0)
    heights = [len(idx) for _, idx in groups]
    fig = Figure(figsize=(10.0, 1.6 + 0.17 * sum(heights) + 0.5 * len(groups)), layout="constrained")
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": heights})[:, 0]
    cmap = ListedColormap([CUSTODY_STATES[k][1] for k in sorted(CUSTODY_STATES)])
    norm = BoundaryNorm(np.arange(-0.5, len(CUSTODY_STATES)), cmap.N)
    for a, (name, idx) in zip(axes, groups):
        a.imshow(c[:, idx].T, aspect="auto", interpolation="nearest", cmap=cmap, norm=norm, origin="upper",
                 extent=(*extent_x, len(idx) - 0.5, -0.5), gid=f"custody:{name}", label=f"custody, {name} objects")
        a.set_yticks(np.arange(len(idx)))
        a.set_yticklabels([object_labels[i] for i in idx], fontsize=6.5 if len(idx) > 20 else 8)
        a.set_ylabel(f"{name} objects")
        a.set_title(f"{name} objects ({len(idx)}); row label: object and time in custody after its first track",
                    fontsize=9, loc="left")
        for spine in a.spines.values():
            spine.set_edgecolor(OKABE_ITO["black"])
    axes[-1].set_xlabel(xlabel)
    legend_outside(axes[0], handles=[Patch(facecolor=CUSTODY_STATES[k][1], edgecolor=OKABE_ITO["black"], lw=0.5,
                                           label=CUSTODY_STATES[k][0]) for k in sorted(CUSTODY_STATES)])
    fig.suptitle(title or "Custody of each object over time")
    return fig


#: below this share of a sensor's looks, its track looks also get their own right-hand axis
TRACK_AXIS_SHARE = 0.1
#: the label of those right-hand axes
TRACK_AXIS = "track looks axis"


def draw_looks(t_s, search, track, *, sensor_labels: Sequence[str], title: str | None = None, ax=None) -> Figure:
    """Search looks and track looks per step, stacked, one panel per sensor (shared count axis).

    t_s (T,) [s]; search, track (T, S) looks per step. ax: optionally the S Axes (rows x 2 past six).
    A sensor whose track looks are under ``TRACK_AXIS_SHARE`` of its looks (a band too thin
    to see on the shared axis, e.g. with unlimited looks) also gets them as a line on a
    right-hand axis of their own (labelled ``TRACK_AXIS``).
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    sa, ta = np.asarray(search, dtype=float), np.asarray(track, dtype=float)
    S = len(sensor_labels)
    for name, a in (("search", sa), ("track", ta)):
        if a.shape != (t.size, S):
            raise ValueError(f"{name}: shape {a.shape}; expected (T, S) = ({t.size}, {S})")
    if S == 0:
        raise ValueError("sensor_labels: no sensors; a figure of per-sensor looks needs at least one")
    x, xlabel = time_axis(t)
    ncols = 1 if S <= 6 else 2
    nrows = -(-S // ncols)
    fig, axes = new_axes(ax, (nrows, ncols), (9.0 * (1 + 0.6 * (ncols - 1)), 1.3 + 1.6 * nrows if S > 1 else 4.2),
                         sharey=True)
    totals = sa + ta
    peak = float(np.nanmax(totals, initial=0.0))
    # the first steps look at the whole field of regard (every cell undecided): an axis up
    # to that peak flattens the rest of the run, so it stops at the 99th percentile of the
    # steps and the peak is named in the title
    typical = float(np.nanpercentile(totals, 99)) if totals.size else 0.0
    clipped = peak > 3.0 * max(typical, 1.0)
    for i, lab in enumerate(sensor_labels):
        a = axes[i % nrows, i // nrows]
        total = sa[:, i] + ta[:, i]
        a.fill_between(x, 0, sa[:, i], step="post", color=OKABE_ITO["sky"], alpha=0.8, lw=0,
                       label="search looks (cells)", gid=f"search:{lab}")
        a.fill_between(x, sa[:, i], total, step="post", color=OKABE_ITO["vermillion"], alpha=0.75, lw=0,
                       label="track looks (on top)", gid=f"track:{lab}")
        a.plot(x, total, drawstyle="steps-post", color=OKABE_ITO["black"], lw=0.8,
               label="all looks", gid=f"total:{lab}")
        a.set_ylabel("looks per step")
        share = ta[:, i].sum() / max(total.sum(), 1.0)
        top = f"; peak {int(total.max(initial=0))} off scale" if clipped and total.max(initial=0) > typical else ""
        a.set_title(f"{lab}: {int(sa[:, i].sum())} search, {int(ta[:, i].sum())} track looks "
                    f"({100 * share:.0f} % track){top}", fontsize=9.5, loc="left")
        count_axis(a, typical if clipped else peak)
        a.grid(alpha=0.3)
        label_bottom(a, i, S, nrows, xlabel)
        if 0.0 < share < TRACK_AXIS_SHARE:  # a thin band on top of the search looks: its own axis too
            b = a.twinx()
            b.set_label(TRACK_AXIS)
            b.plot(x, ta[:, i], drawstyle="steps-post", color=OKABE_ITO["vermillion"], lw=0.9,
                   label="track looks (right axis)", gid=f"track-line:{lab}")
            b.set_ylabel("track looks", color=OKABE_ITO["vermillion"])
            b.tick_params(axis="y", colors=OKABE_ITO["vermillion"])
            count_axis(b, float(ta[:, i].max(initial=0.0)))
    hide_unused(axes, S, nrows, ncols)
    twinned = any(a.get_label() == TRACK_AXIS for a in fig.axes)
    _legend_of_all(fig, axes[0, ncols - 1], x=1.09 if twinned else 1.01)  # clear of a right-hand axis
    fig.suptitle(title or "Search looks and track looks per step", fontsize=11)
    return fig


# ---------------------------------------------------------------------------------
# From a recording
# ---------------------------------------------------------------------------------


def _name(rec) -> str:
    n = str(rec.metadata.get("scenario_name", "")) if isinstance(rec.metadata, dict) else ""
    return n + ": " if n else ""


def _sensor_filter(rec, sensor_id) -> list[int]:
    known = [int(s) for s in rec.sensor_ids]
    if sensor_id is None:
        return known
    ids = [sensor_id] if np.ndim(sensor_id) == 0 else list(sensor_id)
    for s in ids:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or int(s) not in known:
            raise ValueError(f"sensor: {s!r} is not in the recording; expected one of {known}")
    return [int(s) for s in ids]


def pick_tracks(err, n: int = 6, sensor_ids=None) -> list[int]:
    """Track ids of up to ``n`` confirmed tracks with an object, longest first, one per object
    while objects last (``err``: ``ssa.replay.tracking.TrackErrors``)."""
    rows = err.rows
    ok = err.has_object & (rows.status == 1)
    if sensor_ids is not None:
        ok &= np.isin(rows.sensor_ids, sensor_ids)
    if not ok.any():
        return []
    tids, counts = np.unique(rows.track_ids[ok], return_counts=True)
    order = np.argsort(-counts, kind="stable")
    obj = {int(t): int(rows.object_ids[ok][rows.track_ids[ok] == t][-1]) for t in tids[order[:max(4 * n, 24)]]}
    chosen, seen = [], set()
    for t in tids[order].tolist():
        if t in obj and obj[t] not in seen:
            chosen.append(t)
            seen.add(obj[t])
        if len(chosen) == n:
            return chosen
    rest = [t for t in tids[order].tolist() if t not in chosen]
    return chosen + rest[:n - len(chosen)]


def tracks_figure(rec, sensor_id=None, *, track_ids=None, n_tracks: int = 6, ax=None) -> Figure:
    """Position error and 3-sigma bounds of a few tracks (default: the longest confirmed ones
    on distinct objects, of ``sensor_id``'s tracks if given), one panel each."""
    from ssa.replay.tracking import track_errors

    if isinstance(n_tracks, bool) or not isinstance(n_tracks, (int, np.integer)) or n_tracks < 1:
        raise ValueError(f"n_tracks: {n_tracks!r}; expected an integer >= 1 (panels to draw)")
    err = track_errors(rec)
    sids = None if sensor_id is None else _sensor_filter(rec, sensor_id)
    chosen = pick_tracks(err, n_tracks, sids) if track_ids is None else [int(t) for t in track_ids]
    rows = err.rows
    label_of = dict(zip(rec.object_ids.tolist(), rec.object_labels.tolist()))
    panels = []
    for tid in chosen:
        sel = (rows.track_ids == tid) & err.has_object
        if not sel.any():
            raise ValueError(f"track_ids: track {tid} has no row with an object in the recording")
        conf = rows.t_s[sel & (rows.status == 1)]
        oid = int(rows.object_ids[sel][-1])
        cls = {1: "F", 2: "G"}.get(label_of.get(oid), "?")
        # a row labelled with another object (the track took its measurement) is measured
        # against that object: left out of this panel's error line, which is O{oid}'s
        error = err.error[sel].copy()
        other = rows.object_ids[sel] != oid
        error[other] = np.nan
        n_other = int(other.sum())
        note = f"; {n_other} step{'s' if n_other != 1 else ''} labelled with other objects not drawn" if n_other else ""
        panels.append({"label": f"track {tid} of V{int(rows.sensor_ids[sel][0])} on O{oid} ({cls}){note}",
                       "track_id": tid, "t_s": rows.t_s[sel], "error": error, "bound": err.bound_xy[sel],
                       "confirmed_s": float(conf[0]) if conf.size else None})
    if not panels:
        raise ValueError(f"sensor: no confirmed track with an object of sensors {sids} in {rec.path}" if sids else
                         f"{rec.path}: no confirmed track with an object: no track errors to draw{_NO_TRACK_HINT}")
    return draw_track_errors(panels, title=f"{_name(rec)}track position error with 3\u03c3 bounds "
                             "(inertial x, y)", ax=ax)


#: what to do about a recording without a confirmed track (a track confirms after ``confirm_hits`` hits)
_NO_TRACK_HINT = (" (a track is confirmed after tracking.confirm_hits associated measurements: record a longer run; "
                  "`ssa-sim replay FILE` counts the tracks at the end)")


def nees_figure(rec, sensor_id=None, *, ax=None) -> Figure:
    """Mean NEES of the confirmed tracks (of ``sensor_id`` if given) with its 95 % band."""
    from ssa.replay.tracking import nees
    from ssa.track.consistency import average_interval

    ne = nees(rec)
    mean, n, band = ne.mean_confirmed, ne.n_confirmed, ne.band
    if not n.any():
        raise ValueError(f"{rec.path}: no confirmed track with an object: no NEES to draw{_NO_TRACK_HINT}")
    if sensor_id is not None:
        sids = _sensor_filter(rec, sensor_id)
        r = ne.rows
        use = np.isfinite(ne.value) & (r.status == 1) & np.isin(r.sensor_ids, sids)
        T = len(ne.t_s)
        n = np.bincount(r.pos[use], minlength=T)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(n > 0, np.bincount(r.pos[use], weights=ne.value[use], minlength=T) / np.maximum(n, 1),
                            np.nan)
        band = np.full((T, 2), np.nan)
        for c in np.unique(n[n > 0]).tolist():
            band[n == c] = average_interval(4, c)
        if not n.any():
            raise ValueError(f"sensor: no confirmed track with an object of sensors {sids} in {rec.path}")
    who = "" if sensor_id is None else " of " + ", ".join(f"V{s}" for s in _sensor_filter(rec, sensor_id))
    return draw_nees(ne.t_s, mean, band, n, title=f"{_name(rec)}filter consistency: mean NEES of the confirmed "
                     f"tracks{who}", ax=ax)


def custody_figure(rec) -> Figure:
    """Custody raster of every object (off-GEO above, GEO below)."""
    from ssa.replay.tracking import custody_timeline

    cu = custody_timeline(rec)
    T = len(cu.t_s)
    first = np.where(cu.tracked.any(axis=0), cu.tracked.argmax(axis=0), T)
    labels = [f"O{o} {'never tracked' if not np.isfinite(f) else f'{100 * f:.0f} %'}"
              for o, f in zip(cu.object_ids.tolist(), cu.fraction)]
    return draw_custody(cu.t_s, custody_codes(cu.in_custody, cu.tracked, first), object_labels=labels, geo=cu.geo,
                        title=f"{_name(rec)}custody of each object over time")


def looks_figure(rec, sensor_id=None, *, ax=None) -> Figure:
    """Search and track looks per step of each sensor (or only ``sensor_id``)."""
    from ssa.replay.tracking import looks

    lk = looks(rec)
    sids = _sensor_filter(rec, sensor_id)
    cols = [lk.sensor_ids.tolist().index(s) for s in sids]
    kinds = {int(s.id): s.kind for s in rec.sensors}
    return draw_looks(lk.t_s, lk.search[:, cols], lk.track[:, cols],
                      sensor_labels=[f"V{s} ({kinds.get(s, '?')})" for s in sids],
                      title=f"{_name(rec)}search looks and track looks per step", ax=ax)


#: figure name -> wrapper over a Recording with tracking
TRACKING_FIGURES = {"tracks": tracks_figure, "nees": nees_figure, "custody": custody_figure, "looks": looks_figure}
