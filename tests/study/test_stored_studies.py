"""The stored gamma study of docs/studies/ stays reproducible: its script's configuration
(sbss-paper as it was then, 60 s steps and no completion criterion), run again for a few of
its seeds, gives the stored per-run values. A change of the simulator's outcomes, or of
the built-in sbss-paper that the script does not pin, shows up here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from ssa.study import Engine, Table, run_study

STUDIES = Path(__file__).resolve().parents[2] / "docs" / "studies"
OUTCOMES = ("steps", "missed", "false", "misclassified", "observations", "decided", "J_mean", "J_max",
            "objects_correct", "first_correct_mean_s", "geo_final_correct", "o1_first_correct_s",
            "o2_first_correct_s", "o2_final_wrong", "s1_observations", "s2_decided")


def _script():
    spec = importlib.util.spec_from_file_location("sbss_gamma", STUDIES / "sbss_gamma.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_gamma_study_configuration_is_the_one_it_was_run_with():
    s = _script().study_scenario()
    assert s.simulation.step_s == 60.0 and s.decision.completion_entropy is None
    assert s.decision.gamma == 0.05 and s.name == "sbss-paper"


def test_rerunning_two_seeds_of_the_gamma_study_gives_its_stored_rows():
    stored = Table.read_csv(STUDIES / "sbss_gamma_runs.csv")
    res = run_study(_script().study_scenario(), 2, ["decision.gamma=0.1"], master_seed=1, engine=Engine.serial())
    assert res.n_failed == 0
    for row in res.table.rows():
        match = (stored["seed"] == row["seed"]) & np.isclose(stored["decision.gamma"], 0.1)
        assert match.sum() == 1, f"seed {row['seed']} at gamma 0.1 is not in the stored study"
        old = stored.select(match).rows()[0]
        for name in OUTCOMES:
            assert np.isclose(row[name], old[name], rtol=1e-12, equal_nan=True), (name, row[name], old[name])
