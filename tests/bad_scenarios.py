"""The malformed-scenario corpus, importable by any test (``from bad_scenarios import CASES``).

``tests/data/bad_scenarios/`` holds one TOML file per defect and ``EXPECTED.toml`` maps
each file to a substring its error message must contain (the field path, or for an
unreadable file what is wrong). Each file is ``tests/data/scenario_small.toml`` broken
in one place (its first line says how). Every case must make ``ssa-sim validate`` and
``ssa-sim run`` exit 2, naming the field, without a traceback.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

CORPUS_DIR = Path(__file__).resolve().parent / "data" / "bad_scenarios"
VALID_BASE = Path(__file__).resolve().parent / "data" / "scenario_small.toml"


def load_cases() -> list[tuple[Path, str]]:
    """(file path, expected message substring) for every corpus case, in index order."""
    index = tomllib.loads((CORPUS_DIR / "EXPECTED.toml").read_text(encoding="utf-8"))["expected"]
    return [(CORPUS_DIR / name, expected) for name, expected in index.items()]


CASES = load_cases()
