"""The HTML report: every section, tables, embedded images, self-contained."""

from __future__ import annotations

import base64
import re
from html.parser import HTMLParser

import numpy as np
import pytest

from cli.main import main
from ssa.viz import report
from ssa.replay import open_recording


@pytest.fixture(scope="module")
def html_text(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    path = d / "run.mcap"
    assert main(["run", "sbss-paper", "--duration", "14400", "--step", "300", "-q", "-o", str(path)]) == 0
    rec = open_recording(path)
    out = report.write_report(rec, d / "rep", dpi=60, title="sbss <run> & report")
    assert out == d / "rep" / "index.html"
    return out.read_text(encoding="utf-8"), rec


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.imgs, self.sections, self.rows, self._section = [], [], [], {}, None
        self.stack = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "section":
            self._section = a.get("id")
            self.sections.append(self._section)
        if tag == "img":
            self.imgs.append((self._section, a))
        if tag == "tr":
            self.rows[self._section] = self.rows.get(self._section, 0) + 1


def _parse(text):
    p = _Tags()
    p.feed(text)
    p.close()
    return p


def test_every_section_in_order(html_text):
    text, _ = html_text
    p = _parse(text)
    assert p.sections == list(report.SECTIONS)
    for head in ("Summary", "Sensors", "Objects", "Architecture", "Wrong decisions", "Uncertainty maps"):
        assert f">{head}" in text


def test_images_are_embedded_pngs_one_per_figure(html_text):
    text, rec = html_text
    p = _parse(text)
    per = {}
    for section, attrs in p.imgs:
        src = attrs["src"]
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 2000
        assert attrs.get("alt")
        per[section] = per.get(section, 0) + 1
    cells0 = np.asarray(rec.truth_tracks().cells)[:, 0]
    assert per == {"architecture": 1, "metrics": 1, "errors": 2,
                   "cells": len(set(cells0[cells0 >= 0].tolist())), "maps": len(rec.sensor_ids)}


def test_nothing_external(html_text):
    text, _ = html_text
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", text)
    assert "<link" not in text and "<script" not in text and "url(" not in text


def test_tables_one_row_per_sensor_and_object(html_text):
    text, rec = html_text
    p = _parse(text)
    assert p.rows["sensors"] == len(rec.sensor_ids) + 1  # + header
    assert p.rows["objects"] == len(rec.object_ids) + 1
    for s in rec.sensors:
        assert f"<td>{s.name}</td>" in text
    assert "sbss-paper" in text and "completed" in text
    assert re.search(r"<td>seed</td><td>\d+</td>", text)
    assert f"<td>steps recorded</td><td>{rec.n_steps}" in text


def test_status_colours_come_from_the_palette(html_text):
    from ssa.viz.palette import OKABE_ITO, STATUS_COLOURS

    text, _ = html_text
    assert set(STATUS_COLOURS.values()) <= set(OKABE_ITO.values())
    for status, colour in STATUS_COLOURS.items():
        assert f".status-{status}{{color:{colour};" in text
    assert '<td class="status-completed">completed</td>' in text


def test_text_is_escaped(html_text):
    text, _ = html_text
    assert "<title>sbss &lt;run&gt; &amp; report</title>" in text and "<run>" not in text


def test_write_report_refuses_a_file_and_leaves_nothing(tmp_path, html_text):
    _, rec = html_text
    f = tmp_path / "x"
    f.write_text("")
    with pytest.raises(ValueError, match="output"):
        report.write_report(rec, f)
    with pytest.raises(ValueError, match="output"):
        report.write_report(rec, tmp_path / "a" / "b")
    assert [p.name for p in tmp_path.iterdir()] == ["x"]


def test_report_of_a_killed_run_says_so(tmp_path):
    import warnings

    from ssa.sim.build import build_world
    from ssa.io.writer import Recorder
    from ssa.scenario import load_scenario
    from ssa.sim.loop import simulate

    world, run = build_world(load_scenario("sbss-paper").with_overrides(duration_s=7200.0, step_s=300.0))
    path = tmp_path / "run.mcap"
    rec = Recorder(path, run, flush_seconds=0)
    result = simulate(world, record=rec)
    rec.close(outcomes=result.outcomes)
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        partial = open_recording(cut)
    assert partial.truncated and 0 < partial.n_steps < 25
    text = report.render_html(partial, dpi=20)
    assert "(file truncated)" in text and f"{partial.n_steps} of 25 planned" in text
    assert _parse(text).sections == list(report.SECTIONS)


def test_a_recording_with_tracks_gets_the_search_and_track_section(tracking_recording, tmp_path):
    """After the other sections: the looks / tracks / custody lines of ``ssa-sim replay`` and
    the custody, looks, track-error and NEES figures (a recording without tracks has none:
    test_every_section_in_order)."""
    from ssa.replay.tracking import summary_lines

    with open_recording(tracking_recording) as rec:
        text = report.write_report(rec, tmp_path / "rep", dpi=40).read_text(encoding="utf-8")
        lines = summary_lines(rec)
    p = _parse(text)
    assert p.sections == [*report.SECTIONS, report.TRACKING_SECTION]
    assert sum(1 for section, _ in p.imgs if section == report.TRACKING_SECTION) == 4
    tracking = text[text.index(f'<section id="{report.TRACKING_SECTION}"'):]
    assert ">Search and track<" in tracking and all(f"<p>{line}</p>" in tracking for line in lines)


def test_a_tracked_run_without_a_confirmed_track_gets_a_note_not_an_error(tmp_path):
    """One 60 s step of a tracked run: nothing is confirmed yet. The report still writes
    (exit 0), with the custody and looks figures and a note in place of the track-error and
    NEES figures, which draw confirmed tracks only."""
    from cli.main import main

    p = tmp_path / "one.mcap"
    assert main(["run", "leo-meo-mix", "--duration", "60", "--set", "tracking.enabled=true", "-q", "-o", str(p)]) == 0
    assert main(["report", str(p), "-o", str(tmp_path / "rep"), "-q"]) == 0
    text = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    parsed = _parse(text)
    assert parsed.sections == [*report.SECTIONS, report.TRACKING_SECTION]
    assert sum(1 for section, _ in parsed.imgs if section == report.TRACKING_SECTION) == 2
    assert "No confirmed track with an object yet: no track errors or NEES to draw." in text


def test_cell_figures_are_capped_and_the_rest_named(html_text, monkeypatch):
    """A population of objects would give a figure per start cell (a second each): the report draws
    the first MAX_CELL_FIGURES and names the objects whose cells it leaves out."""
    _, rec = html_text
    starts = np.asarray(rec.truth_tracks().cells)[:, 0]
    distinct = list(dict.fromkeys(int(c) for c in starts if c >= 0))
    assert len(distinct) >= 3
    monkeypatch.setattr(report, "MAX_CELL_FIGURES", 2)
    p = _parse(report.render_html(rec, dpi=30))
    cells = [a for section, a in p.imgs if section == "cells"]
    assert [a["alt"] for a in cells] == [f"cell {c}" for c in distinct[:2]]
    text = report.render_html(rec, dpi=30)
    left = [o.id for o, c in zip(rec.objects, starts) if c >= 0 and int(c) not in distinct[:2]]
    assert f"first 2 objects are drawn; not drawn: {', '.join(f'O{i}' for i in left)}" in text


def test_an_unwritable_output_is_refused_before_any_figure(html_text, monkeypatch, capsys):
    _, rec = html_text

    def drawn(*a, **k):
        raise AssertionError("the report was drawn before its output was checked")

    monkeypatch.setattr(report, "render_html", drawn)
    assert main(["report", str(rec.path), "-o", "/proc/self", "--overwrite"]) == 2
    assert "--output: '/proc/self" in capsys.readouterr().err
