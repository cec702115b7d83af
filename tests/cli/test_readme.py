"""The README stays true: its set-up run and every command of its Use section run, in
order, in a fresh directory, as a new user would type them; each exits 0 without a
traceback and writes the files it names. The library example runs too."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text()
OUTPUT_FLAGS = {"-o", "--output", "--plot", "--csv", "--metrics-csv", "--summary", "--series", ">"}


def _blocks(lang: str, section: str) -> list[str]:
    part = README.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"```{lang}\n(.*?)```", part, flags=re.S)


def _commands() -> list[str]:
    setup = [line for line in _blocks("bash", "Set up")[0].splitlines() if "ssa-sim" in line]
    first = [setup[0].split("&&")[-1].strip()]  # the install is this test's environment; the run is not
    use = []
    for block in _blocks("bash", "Use"):
        for line in block.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line.startswith("ssa-sim"):
                use.append(line)
    return first + use


def _outputs(command: str) -> list[str]:
    words = shlex.split(command.replace(">", " > "))
    return [words[i + 1] for i, w in enumerate(words[:-1]) if w in OUTPUT_FLAGS]


def test_readme_has_the_two_setup_commands_first():
    setup = _blocks("bash", "Set up")[0].strip().splitlines()
    assert setup == ['python3 -m pip install -e ".[dev]" && ssa-sim run', "python3 -m pytest -n auto"]
    assert README.index("## Set up") < README.index("## What it is")


@pytest.mark.slow
def test_every_readme_command_works_from_a_fresh_directory(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO), "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    for command in _commands():
        proc = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=900)
        assert proc.returncode == 0, f"{command!r} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr, f"{command!r}:\n{proc.stderr[-3000:]}"
        for out in _outputs(command):
            target = tmp_path / out
            assert target.exists() and (target.is_dir() or target.stat().st_size > 0), f"{command!r}: no {out}"


@pytest.mark.slow
def test_the_readme_library_example_runs(tmp_path):
    (code,) = _blocks("python", "Use")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)},
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip()
