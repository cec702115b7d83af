"""Shared pytest fixtures."""

import numpy as np
import pytest

#: the longest slow checks (and xdist groups), longest first, with their seconds on a
#: 2-core machine (``pytest -m slow --durations`` in clean-clone CI runs): collected first,
#: so that ``pytest -n auto --dist loadgroup --no-loadscope-reorder`` (.ci/run) starts them
#: at once and spreads the short ones around them, instead of ending on one long test with
#: the other core idle
LONGEST_FIRST = (
    "tests/sim/test_tracking_acceptance.py",  # 760 s (880-1,000 before c8a76df), one xdist group
    "tests/replay/test_replay_sbss.py::test_stories_over_twenty_seeds",  # 355 s (520)
    "tests/sim/test_sbss_paper.py",  # 160 s (240-260) on a 2-process pool, one xdist group
    "tests/cli/test_readme.py::test_every_readme_command_works_from_a_fresh_directory",  # 155 s (180-220)
    "tests/cli/test_cli_readers_damage.py::test_mutated_recordings_through_every_reader_many",  # 6 x 65 s
    "tests/sim/test_transition_sim.py::test_advection_halves_off_geo_missed_detections_on_leo_meo_mix",  # 115 s (130-160)
)


def pytest_collection_modifyitems(config, items):
    """Collect :data:`LONGEST_FIRST` first, in its order; the rest keep theirs."""
    def rank(item):
        return next((i for i, p in enumerate(LONGEST_FIRST) if item.nodeid.startswith(p)), len(LONGEST_FIRST))

    items.sort(key=rank)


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
