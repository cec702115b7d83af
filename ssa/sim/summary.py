"""End-of-run summary: per sensor and per object, as plain-text tables and as data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa.core.outcomes import GeoOutcome, is_geo
from ssa.sim.tracking_totals import custody_shares
from ssa.io.text import SENSOR_COLUMNS, SENSOR_LEGEND, budget_text, format_table, tracking_lines
from ssa.core.labels import LABEL_NAMES

#: what the belief transition that ran means for objects that move between cells
TRANSITION_WORDS = {
    "identity": "identity transition, as in Wang (2011): an object that moves on is not followed",
    "keplerian-advection": "keplerian-advection transition: beliefs drift with near-circular orbits",
}

__all__ = ["LABEL_NAMES", "ObjectStatus", "format_summary", "is_geo", "object_statuses", "summary_dict"]


@dataclass(frozen=True)
class ObjectStatus(GeoOutcome):
    """An object's fate in a run: its outcome (``ssa.core.outcomes``) and the end state at its final cell.

    Times in s from the epoch; None where it never happened.
    """

    final_cell: int
    final_observers: tuple[int, ...]  # sensor ids whose belief absorbed observations of its final cell
    final_correct: tuple[int, ...]  # those of them that end with the correct decision there
    final_undecided: tuple[int, ...] = ()  # those of them that end undecided there (no decision, so not wrong)


def object_statuses(world, result) -> list[ObjectStatus]:
    """Per object: first view, first correct decision, and the end state at its final cell."""
    out = []
    a = getattr(world.objects, "a", np.full(len(world.object_ids), np.nan))
    e = getattr(world.objects, "e", np.full(len(world.object_ids), np.nan))
    geo = is_geo(a, e) if len(world.object_ids) else np.zeros(0, bool)
    ids = world.sensors.ids
    for i, oc in enumerate(result.outcomes):
        c = int(result.final_object_cells[i]) if len(result.final_object_cells) else -1
        if c >= 0:
            observers = np.flatnonzero(result.final_n_obs[:, c] > 0)
            ok = observers[result.final_decided[observers, c] & (result.final_decision[observers, c] == oc.label)]
            open_ = observers[~result.final_decided[observers, c]]
        else:
            observers = ok = open_ = np.empty(0, dtype=int)
        out.append(ObjectStatus(
            id=oc.id, label=oc.label, geo=bool(geo[i]), first_view_s=oc.first_view_s,
            first_correct_s=oc.first_correct_s, first_correct_sensor=oc.first_correct_sensor,
            final_cell=c, final_observers=tuple(int(ids[s]) for s in observers),
            final_correct=tuple(int(ids[s]) for s in ok), final_undecided=tuple(int(ids[s]) for s in open_),
        ))
    return out


def _hours(t: float | None) -> str:
    return "never" if t is None else f"{t / 3600.0:.2f} h"


def format_summary(world, result) -> str:
    """The run summary printed by ``ssa-sim run``: one table per sensor, one per object."""
    m = result.metrics
    T = result.n_steps
    lines = [f"{T} steps of {world.step_s:g} s ({T * world.step_s / 3600.0:.1f} h simulated) "
             f"in {result.wall_time_s:.2f} s wall" + (" [interrupted]" if result.interrupted else "")]
    rows = []
    for i, sid in enumerate(world.sensors.ids):
        last = (lambda name: m[name][-1, i]) if T else (lambda name: 0)
        rows.append([str(int(sid)), world.sensors.names[i] or "-", world.sensors.kinds[i],
                     f"{int(last('n_obs_total'))}", f"{last('J'):.4f}", f"{int(last('n_decided'))}",
                     f"{int(last('missed'))}", f"{int(last('false'))}", f"{int(last('misclassified'))}"])
    lines += ["", "sensors (final step)", format_table(SENSOR_COLUMNS, rows), SENSOR_LEGEND]
    statuses = object_statuses(world, result)
    if statuses:
        rows = []
        for s in statuses:
            verdict = (f"{len(s.final_correct)}/{len(s.final_observers)} observers correct"
                       + (f", {len(s.final_undecided)} undecided" if s.final_undecided else "")
                       if s.final_observers else "cell never observed")
            rows.append([str(s.id), LABEL_NAMES[s.label], "GEO" if s.geo else "off-GEO",
                         _hours(s.first_view_s),
                         _hours(s.first_correct_s) + (f" (sensor {s.first_correct_sensor})"
                                                     if s.first_correct_sensor is not None else ""),
                         str(s.final_cell), verdict])
        lines += ["", "objects",
                  format_table(["id", "class", "orbit", "first view", "first correct decision", "final cell",
                          "end state at final cell"], rows)]
        geo_ok = [s for s in statuses if s.geo]
        off = [s for s in statuses if not s.geo]
        if geo_ok:
            good = sum(1 for s in geo_ok if s.final_observers and len(s.final_correct) == len(s.final_observers))
            lines.append(f"GEO objects decided correctly by every sensor that observed their cell: {good}/{len(geo_ok)}")
        if off:
            good = sum(1 for s in off if s.final_observers and len(s.final_correct) == len(s.final_observers))
            words = TRANSITION_WORDS.get(world.transition, world.transition + " transition")
            if world.tracking is not None and world.tracking.enabled:
                words = f"{world.transition} transition with tracks carrying their objects' occupancy"
            lines.append(f"off-GEO objects decided correctly at their final cell by every observer: {good}/{len(off)}"
                         f" ({words})")
        undecided = sum(1 for s in statuses if s.final_undecided
                        and len(s.final_correct) + len(s.final_undecided) == len(s.final_observers))
        if undecided:  # with a transition model the map keeps reopening cells: undecided is not wrong
            lines.append(f"objects with no wrong decision at their final cell but some observer still undecided "
                         f"there: {undecided}/{len(statuses)}")
    lines += _tracking_lines(world, result, np.array([s.geo for s in statuses], dtype=bool))
    if int(result.shared_cells.max(initial=0)):
        lines.append(f"cells shared by several objects: up to {int(result.shared_cells.max())} at a step "
                     f"({int((result.shared_cells > 0).sum())} steps); the lowest object id sets the cell's state")
    return "\n".join(lines)


def _tracking_lines(world, result, geo: np.ndarray) -> list[str]:
    """Search and track, when it ran: looks, tracks, custody (over the tracked objects, and
    over those off GEO: ``geo`` (No,) bool), position error."""
    tr = result.extra.get("tracking")
    if tr is None or not result.n_steps:
        return []
    budget = world.tracking.budget
    limit = budget_text(None if np.all(budget < 0) else int(budget.max()), world.tracking.allocation)
    tracks = None
    if world.tracking.enabled:
        share, tracked = custody_shares(tr)
        off = tracked & ~geo
        tracks = {"live": int(tr["n_tracks"][-1].sum()), "sensors": len(world.sensors), "tracked": int(tracked.sum()),
                  "objects": len(world.object_ids), "in_custody": int(tr["in_custody"][-1]),
                  "custody": float(share[tracked].mean()) if tracked.any() else None,
                  "custody_off_geo": float(share[off].mean()) if off.any() else None,
                  "error_km": tr["error_median_km"]}
    return ["", *tracking_lines(int(tr["search_looks"].sum()), int(tr["track_looks"].sum()), budget=limit,
                                tracks=tracks)]


def summary_dict(result) -> dict:
    """Small JSON-able summary stored with the recording: reproducible, no wall-clock facts."""
    m = result.metrics
    return {
        "steps": int(result.n_steps),
        "sensors": {
            str(int(sid)): {
                "n_obs_total": int(m["n_obs_total"][-1, i]) if result.n_steps else 0,
                "J_final": float(m["J"][-1, i]) if result.n_steps else None,
                "n_decided": int(m["n_decided"][-1, i]) if result.n_steps else 0,
                "missed": int(m["missed"][-1, i]) if result.n_steps else 0,
                "false": int(m["false"][-1, i]) if result.n_steps else 0,
                "misclassified": int(m["misclassified"][-1, i]) if result.n_steps else 0,
            }
            for i, sid in enumerate(result.sensor_ids)
        },
    }
