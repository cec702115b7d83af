"""The stored gamma study of docs/studies/ stays reproducible: its script's configuration
(sbss-paper as it was then, 60 s steps and no completion criterion), run again for a few of
its seeds, gives the stored per-run values. A change of the simulator's outcomes, or of
the built-in sbss-paper that the script does not pin, shows up here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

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


def test_off_geo_custody_columns_reproduce_the_tracking_studys_custody():
    """custody_off_geo_mean / _min of a montecarlo row are the tracking study's custody of the
    off-GEO objects (docs/studies/tracking/runs.csv, computed by the study's own measure,
    from the step records): its first seed, tracking on the identity map, a day."""
    import csv
    import warnings

    from ssa.scenario import load_scenario
    from ssa.sim.build import build_world
    from ssa.sim.loop import simulate
    from ssa.study.runs import run_metrics

    runs = Path(__file__).resolve().parents[2] / "docs" / "studies" / "tracking" / "runs.csv"
    row = next(r for r in csv.DictReader(runs.open()) if (r["scenario"], r["config"]) == ("leo-meo-mix",
                                                                                       "tracking/unlimited"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = load_scenario("leo-meo-mix", {"tracking.enabled": True, "simulation.seed": int(row["seed"])})
    world, _ = build_world(s)
    m = run_metrics(s, world, simulate(world))
    assert m["custody_off_geo_mean"] == pytest.approx(float(row["custody_mean"]), rel=1e-12)
    assert m["custody_off_geo_min"] == pytest.approx(float(row["custody_min"]), rel=1e-12)
    assert m["custody_mean"] > m["custody_off_geo_mean"]  # on this seed the GEO objects raise the mean over all
