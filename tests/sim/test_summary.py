"""The end state of each object in the run summary (``ssa.sim.summary``): correct, wrong and
undecided observers of its final cell, checked against a plain loop over the result arrays."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ssa.sim.loop import simulate
from ssa.sim.summary import format_summary, object_statuses


@pytest.fixture(scope="module")
def run(small_world):
    world, _ = small_world
    return world, simulate(world)


def _by_loop(world, result, i):
    """(observers, correct, undecided) sensor ids at object i's final cell, one sensor at a time."""
    c = int(result.final_object_cells[i])
    obs, ok, open_ = [], [], []
    for s, sid in enumerate(world.sensors.ids):
        if result.final_n_obs[s, c] > 0:
            obs.append(int(sid))
            if not result.final_decided[s, c]:
                open_.append(int(sid))
            elif result.final_decision[s, c] == result.outcomes[i].label:
                ok.append(int(sid))
    return tuple(obs), tuple(ok), tuple(open_)


@pytest.mark.parametrize("undecide", [False, True])
def test_observers_split_into_correct_wrong_and_undecided(run, undecide):
    world, result = run
    if undecide:  # every observer of the first object's final cell undecided there
        decided = result.final_decided.copy()
        decided[:, int(result.final_object_cells[0])] = False
        result = dataclasses.replace(result, final_decided=decided)
    statuses = object_statuses(world, result)
    assert statuses
    for i, s in enumerate(statuses):
        if s.final_cell < 0:
            continue
        obs, ok, open_ = _by_loop(world, result, i)
        assert (s.final_observers, s.final_correct, s.final_undecided) == (obs, ok, open_)
        assert not set(ok) & set(open_)
    text = format_summary(world, result)
    first = statuses[0]
    if undecide and first.final_observers:
        n = len(first.final_observers)
        assert first.final_correct == () and len(first.final_undecided) == n
        assert f"0/{n} observers correct, {n} undecided" in text
        assert "but some observer still undecided there: " in text
    undecided = [s for s in statuses if s.final_undecided]
    assert ("still undecided there" in text) == any(
        len(s.final_correct) + len(s.final_undecided) == len(s.final_observers) for s in undecided)


def test_the_count_of_objects_only_undecided(run):
    world, result = run
    decided = np.zeros_like(result.final_decided)  # nothing decided anywhere: nobody wrong
    result = dataclasses.replace(result, final_decided=decided)
    statuses = object_statuses(world, result)
    seen = [s for s in statuses if s.final_observers]
    assert seen
    assert f"still undecided there: {len(seen)}/{len(statuses)}" in format_summary(world, result)
