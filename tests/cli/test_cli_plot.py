"""``ssa-sim plot`` and ``ssa-sim report`` as a user meets them: files written, exit codes, messages, nothing left behind."""

from __future__ import annotations

from pathlib import Path

import pytest

from cli.main import main

MAGIC = {"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF"}


def _rc(argv) -> int:
    """Exit code of ``ssa-sim argv`` (argparse's own usage errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    p = tmp_path_factory.mktemp("cliplot") / "run.mcap"
    assert main(["run", "sbss-paper", "--duration", "10800", "--step", "300", "-q", "-o", str(p)]) == 0
    return p


@pytest.mark.parametrize("figure,extra,ext", [
    ("architecture", ["--step", "5"], "png"),
    ("architecture", ["--frame", "inertial"], "svg"),
    ("cell", ["--cell", "97"], "png"),
    ("cell", ["--cell", "6", "--sensor", "1", "--state", "0"], "pdf"),
    ("map", ["--sensor", "2", "--step", "-1"], "png"),
    ("map", [], "svg"),
    ("errors", [], "png"),
    ("errors", ["--sum"], "pdf"),
    ("metrics", ["--sensor", "1"], "png"),
])
def test_each_figure_is_written_in_the_format_of_its_extension(recording, tmp_path, capsys, figure, extra, ext):
    out = tmp_path / f"fig.{ext}"
    assert main(["plot", str(recording), "--figure", figure, *extra, "-o", str(out)]) == 0
    assert out.read_bytes().startswith(MAGIC[ext])
    assert out.stat().st_size > 5000
    assert capsys.readouterr().out == f"wrote {out}\n"  # names what it wrote, like the other commands


def test_plot_quiet_prints_nothing_and_overwrite_is_asked_for(recording, tmp_path, capsys):
    out = tmp_path / "m.png"
    assert main(["plot", str(recording), "--figure", "metrics", "-q", "-o", str(out)]) == 0
    assert capsys.readouterr().out == ""
    before = out.read_bytes()
    assert main(["plot", str(recording), "--figure", "errors", "-o", str(out)]) == 2
    assert "--output" in capsys.readouterr().err and out.read_bytes() == before
    assert main(["plot", str(recording), "--figure", "errors", "--overwrite", "-o", str(out)]) == 0
    assert out.read_bytes() != before and capsys.readouterr().out == f"wrote {out}\n"


@pytest.mark.parametrize("flag", ["-V", "--version"])
def test_version_short_and_long(capsys, flag):
    from ssa.version import __version__

    assert _rc([flag]) == 0
    assert capsys.readouterr().out.strip() == f"ssa-sim {__version__}"


@pytest.mark.parametrize("args,field", [
    (["--figure", "histogram"], "--figure"),
    (["--figure", "cell"], "--cell"),
    (["--figure", "cell", "--cell", "500"], "--cell"),
    (["--figure", "map", "--step", "9999"], "--step"),
    (["--figure", "architecture", "--step", "-9999"], "--step"),
    (["--figure", "map", "--sensor", "42"], "--sensor"),
    (["--figure", "cell", "--cell", "3", "--sensor", "42"], "--sensor"),
    (["--figure", "cell", "--cell", "3", "--state", "7"], "--state"),
    (["--figure", "metrics", "--cell", "3"], "--cell"),
    (["--figure", "errors", "--step", "3"], "--step"),
    (["--figure", "map", "--dpi", "0"], "--dpi"),
])
def test_bad_arguments_exit_2_naming_the_field_and_leave_no_file(recording, tmp_path, capsys, args, field):
    out = tmp_path / "out.png"
    assert _rc(["plot", str(recording), *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("step", ["-9999", "9999"])
def test_a_step_out_of_range_is_quoted_as_typed(recording, tmp_path, capsys, step):
    from ssa.replay import open_recording

    with open_recording(recording) as rec:
        n = rec.n_steps
    assert _rc(["plot", str(recording), "--figure", "architecture", "--step", step, "-o", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err
    assert f"--step: {step} is out of range; the recording has steps 0..{n - 1} (or -{n}..-1 from the end)" in err


@pytest.mark.parametrize("name", ["out.jpg", "out", "nodir/out.png"])
def test_bad_output_paths_exit_2(recording, tmp_path, capsys, name):
    assert main(["plot", str(recording), "--figure", "metrics", "-o", str(tmp_path / name)]) == 2
    assert "--output" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_an_empty_output_name_is_quoted_as_typed(recording, capsys):
    assert main(["plot", str(recording), "--figure", "metrics", "-o", ""]) == 2
    assert "--output: '' is empty; expected a value" in capsys.readouterr().err
    from ssa.viz import plots

    with pytest.raises(ValueError, match=r"^output: ''; expected a file name ending in"):  # the library, as typed
        plots.figure_format("")


def test_more_frames_than_steps_is_said(recording, tmp_path, capsys):
    from ssa.replay import open_recording

    with open_recording(recording) as rec:
        n = rec.n_steps
    out = tmp_path / "map.gif"
    assert main(["plot", str(recording), "--figure", "map", "--frames", str(n + 50), "-o", str(out)]) == 0
    cap = capsys.readouterr()
    assert f"ssa-sim: warning: --frames {n + 50}: the recording has {n} steps; one frame each" in cap.err
    assert cap.out == f"wrote {out}: {n} frames\n"


def test_map_animation_as_gif(recording, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "map.gif"
    assert main(["plot", str(recording), "--figure", "map", "--sensor", "1", "--frames", "5", "-o", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}: 5 frames\n"
    with Image.open(out) as im:
        assert im.n_frames == 5


@pytest.mark.parametrize("args,field", [
    (["--figure", "cell", "--cell", "3", "-o", "a.gif"], "--output"),
    (["--figure", "map", "--frames", "3", "-o", "a.png"], "--frames"),
    (["--figure", "map", "--frames", "0", "-o", "a.gif"], "--frames"),
    (["--figure", "map", "--step", "3", "-o", "a.gif"], "--step"),
    (["--figure", "map", "--sensor", "42", "-o", "a.gif"], "--sensor"),
])
def test_bad_animation_requests_exit_2(recording, tmp_path, capsys, monkeypatch, args, field):
    monkeypatch.chdir(tmp_path)
    assert _rc(["plot", str(recording), *args]) == 2
    assert field in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_missing_or_foreign_recording_exits_2(tmp_path, capsys):
    (tmp_path / "notes.mcap").write_text("hello")
    for src in (tmp_path / "none.mcap", tmp_path / "notes.mcap"):
        assert main(["plot", str(src), "--figure", "metrics", "-o", str(tmp_path / "m.png")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("ssa-sim: error:") and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.mcap"]


def test_report_cli_writes_one_html_file(recording, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", str(recording), "-o", str(out), "--dpi", "20"]) == 0
    assert f"report: {out / 'index.html'}" in capsys.readouterr().out
    assert [p.name for p in out.iterdir()] == ["index.html"]
    assert "<!DOCTYPE html>" in (out / "index.html").read_text()


def test_report_cli_bad_output_exit_2(recording, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["report", str(recording), "-o", str(f)]) == 2
    assert main(["report", str(recording), "-o", str(tmp_path / "no" / "dir")]) == 2
    assert main(["report", str(tmp_path / "none.mcap"), "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("ssa-sim: error:") == 3 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_a_failed_overwrite_keeps_the_old_figure(tmp_path, monkeypatch, capsys):
    """--overwrite replaces a figure only with a complete one: a failing save leaves the old file."""
    from cli.main import main
    from ssa.viz import plots

    rec = tmp_path / "r.mcap"
    assert main(["run", str(Path(__file__).resolve().parents[1] / "data" / "scenario_small.toml"), "-q",
                 "-o", str(rec)]) == 0
    out = tmp_path / "m.png"
    out.write_bytes(b"the user's earlier figure")

    def broken(self, fname, *a, **k):
        Path(fname).write_bytes(b"half a png")
        raise RuntimeError("disk trouble")

    monkeypatch.setattr(plots.Figure, "savefig", broken)
    with pytest.raises(RuntimeError):
        main(["plot", str(rec), "--figure", "metrics", "-o", str(out), "--overwrite"])
    assert out.read_bytes() == b"the user's earlier figure"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.png", "r.mcap"]
