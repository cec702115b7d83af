#!/usr/bin/env python3
"""Rebuild docs/gallery/: the SBSS figures of Wang (2011, 5.4.4) from a fresh sbss-paper run.

    python3 docs/make_gallery.py                 # runs sbss-paper (2 sidereal days, 10 s steps; ~30 s)
    python3 docs/make_gallery.py --recording R   # draw from an existing recording instead

Writes PNGs at 100 dpi and ``docs/gallery/README.md`` (links, captions, and facts
read from the run, so the text always matches the images). Cell numbers are ssa-sim's
(``ring * 12 + sector``); the scenario file explains the seed's numbering (seed cell
19 = 97, 59 = 101, 61 = 6, 41 = 4).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from cli.main import main as ssa_sim  # noqa: E402
from ssa.viz import plots  # noqa: E402
from ssa.replay import open_recording  # noqa: E402

DPI = 100


def _hm(t_s) -> str:
    if t_s is None:
        return "never"
    d, r = divmod(float(t_s), 86400.0)
    return (f"{int(d)} d " if d else "") + f"{int(r // 3600)} h {int(r % 3600 // 60)} min"


def _first_move(rec, cell: int, sensor: int, state: int) -> float | None:
    """First time [s] sensor's P(X = state) in ``cell`` leaves its initial value."""
    series = rec.cell_series(cell, sensor_id=sensor)
    p = series.probabilities[0, :, state]
    moved = abs(p - p[0]) > 1e-12
    return float(series.t_s[moved.argmax()]) if moved.any() else None


def _thick(rec, cell: int, seed_state: int) -> str:
    """Which probability the cell figure draws thick, against the one the seed plots."""
    k = plots.default_cell_states(rec, cell)[0]
    name = plots.state_names(rec.n_states)[k]
    why = "the class of the object starting there" if k else "no object starts there"
    same = "as Wang (2011) plots" if k == seed_state else f"Wang (2011) plots P(X = {seed_state})"
    return f"thick: P(X = {k}: {name}), {why}; {same}"


def build(rec, out: Path) -> list[tuple[str, str, str]]:
    """Draw every gallery figure of ``rec`` into ``out``; returns (file, seed figure, caption) rows."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []

    def save(fig, name, seed, caption):
        plots.save_figure(fig, out / name, dpi=DPI)
        rows.append((name, seed, caption))

    truth = rec.truth_tracks()
    cells0 = {int(i): int(c) for i, c in zip(truth.ids, truth.cells[:, 0])}
    save(plots.architecture_figure(rec, 0), "architecture.png", "5.11",
         "Space system architecture at t = 0, Earth-fixed frame: 120 cells, GEO (dashed), the space sensor V1 "
         "(star) with its track over the run, ground sensors V2-V5 (triangles), fields of regard shaded per "
         "sensor, objects as diamonds (F black, G vermillion) with their tracks (dotted).")
    mid = rec.n_steps // 2
    save(plots.architecture_figure(rec, mid, frame="inertial"), "architecture_inertial.png", "5.11",
         f"The same at step {mid} (t = {rec.t_s[mid] / 3600:.1f} h) in the inertial frame: the grid has turned "
         "with the Earth, GEO objects ride along with it, V1's orbit is the ellipse.")
    c1, c2 = cells0.get(1, 97), cells0.get(2, 101)
    t1 = _first_move(rec, c1, 1, 2)
    save(plots.cell_figure(rec, c1, [1, 2]), f"cell_{c1:03d}_O1.png", "5.12",
         f"O1 (class G, GEO) in cell {c1}: P(X = k) of the three states ({_thick(rec, c1, 2)}) "
         f"and the entropy H for V1 (space) and V2 (ground). V2 watches the cell "
         f"from the start; V1's belief first moves at {_hm(t1)} (Wang 2011: 1 d 11 h 37 min).")
    t2 = _first_move(rec, c2, 1, 1)
    save(plots.cell_figure(rec, c2, [1]), f"cell_{c2:03d}_O2.png", "5.13",
         f"O2 (class F, GEO) in cell {c2}, seen only by V1: P(X = k) ({_thick(rec, c2, 1)}) and H; "
         "V1's belief first moves at "
         f"{_hm(t2)} (Wang 2011: 3 h 50 min).")
    save(plots.cell_figure(rec, 6, [1]), "cell_006_V1.png", "5.14 (a)",
         f"Cell 6 (cell 61 in Wang 2011), which the LEO object O3 crosses every orbit: P(X = k) ({_thick(rec, 6, 0)}) "
         "and H for V1. The "
         "identity belief model cannot follow a moving object (Wang 2011, 5.4.4).")
    save(plots.cell_figure(rec, 4, [3]), "cell_004_V3.png", "5.14 (b)",
         f"Cell 4 (cell 41 in Wang 2011) under the LEO radar V3: P(X = k) ({_thick(rec, 4, 0)}) and H.")
    c4 = cells0.get(4, -1)
    if c4 >= 0:
        save(plots.cell_figure(rec, c4, [1, 5]), f"cell_{c4:03d}_O4.png", "5.15",
             f"Cell {c4}, where the MEO object O4 starts: P(X = k) ({_thick(rec, c4, 0)}) and H for V1 and V5.")
    save(plots.errors_figure(rec, combine=True), "errors.png", "5.4",
         "Missed (solid) and false (dashed) detections, summed over the five sensors' maps; the title says "
         "which kind of wrong decision never happened. The non-GEO objects keep some cells wrong (Wang 2011, 5.4.4).")
    save(plots.errors_figure(rec), "errors_per_sensor.png", "5.4", "The same with one panel per sensor.")
    save(plots.metrics_figure(rec), "metrics.png", "-",
         "Uncertainty cost J (5.17) and observation cost c_obs = gamma J per sensor; line styles and markers "
         "tell apart sensors whose costs coincide (V3 and V4).")
    last = rec.n_steps - 1
    for sid in (1, 2):
        save(plots.map_figure(rec, sid, last), f"map_V{sid}.png", "5.3 (style)",
             f"V{sid}'s uncertainty map (entropy per cell) after the last step, with its decisions (markers) "
             "and the true objects (open diamonds).")
    return rows


def write_readme(rec, out: Path, rows) -> None:
    md = rec.metadata
    lines = [
        "# Gallery: the SBSS run (Wang 2011, section 5.4.4)",
        "",
        "Generated by `python3 docs/make_gallery.py` from a fresh `ssa-sim run sbss-paper` "
        f"(random seed {md.get('seed', '?')}, {rec.n_steps} steps of {rec.step_s:g} s = "
        f"{rec.t_s[-1] / 3600:.2f} h, status {rec.status}, ssa-sim {md.get('version', '?')}). "
        "Do not edit by hand; rerun the script. See `docs/figures.md` for the figure functions and CLI.",
        "",
        "| figure | Wang (2011) | what it shows |",
        "| --- | --- | --- |",
    ]
    for name, seed, caption in rows:
        lines.append(f"| [![{name}]({name})]({name}) | {seed} | {caption} |")
    lines.append("")
    (out / "README.md").write_text("\n".join(lines), encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recording", help="use this recording instead of running sbss-paper")
    ap.add_argument("--out", default=str(REPO / "docs" / "gallery"), help="output directory")
    args = ap.parse_args(argv)
    out = Path(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.recording) if args.recording else Path(tmp) / "sbss-paper.mcap"
        if not args.recording:
            rc = ssa_sim(["run", "sbss-paper", "-q", "-o", str(path)])
            if rc != 0:
                return rc
        rec = open_recording(path)
        for old in out.glob("*.png"):
            old.unlink()
        rows = build(rec, out)
        write_readme(rec, out, rows)
    print(f"gallery: {len(rows)} figures in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
