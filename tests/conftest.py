"""Shared pytest fixtures."""

import numpy as np
import pytest


@pytest.fixture
def fp_raise():
    """Make numpy floating-point errors raise inside a kernel test."""
    with np.errstate(all="raise"):
        yield


@pytest.fixture(scope="session")
def tiny_recording(tmp_path_factory):
    """A short recording (16 steps, 2 sensors, 2 objects: ``tests.mutants.lean_scenario``) in many small
    chunks: the seed of the mutation tests of the recording readers (``tests/mutants.py``)."""
    from tests.mutants import lean_scenario, record_small

    path = tmp_path_factory.mktemp("tiny_recording") / "tiny.mcap"
    record_small(path, duration_s=900.0, chunk_size=2048, scenario=lean_scenario())
    return path


SMALL_SCENARIO = "tests/data/scenario_small.toml"


@pytest.fixture(scope="session")
def small_world():
    """(World, RunInfo) of ``tests/data/scenario_small.toml`` (48 cells, 2 sensors, 121 steps),
    built once for the session; worlds are frozen, so tests vary them with
    ``dataclasses.replace``."""
    from pathlib import Path

    from ssa.scenario import load_scenario
    from ssa.sim.build import build_world

    return build_world(load_scenario(Path(__file__).resolve().parent / "data" / "scenario_small.toml"),
                       command_line=f"ssa-sim run {SMALL_SCENARIO}")


@pytest.fixture(scope="session")
def small_recording(tmp_path_factory):
    """A complete recording of ``tests/data/scenario_small.toml`` (every step, closed), made
    once for the session; tests that change it work on a copy."""
    from tests.mutants import record_small

    path = tmp_path_factory.mktemp("small_recording") / "small.mcap"
    record_small(path)
    return path


@pytest.fixture(scope="session")
def tracking_recording(tmp_path_factory):
    """2.5 h of ``leo-meo-mix`` with ``[tracking] enabled``, recorded once for the session
    (the replay and figure tests of tracking read it; tests that change it use a copy)."""
    from ssa.scenario import load_scenario, scenario_with
    from ssa.sim.build import build_world
    from ssa.sim.run import record_world

    path = tmp_path_factory.mktemp("tracking_recording") / "leo-meo-mix-tracking.mcap"
    sc = scenario_with(load_scenario("leo-meo-mix"), {"tracking.enabled": True, "simulation.duration_s": 9000.0})
    world, run = build_world(sc, command_line="ssa-sim run leo-meo-mix --set tracking.enabled=true")
    record_world(world, run, path)
    return path
