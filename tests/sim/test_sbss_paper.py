"""The SBSS study of Wang (2011) 5.4.4 on the built-in default scenario, as the user sees it.

Wang (2011) reports one realisation. Here the geometry of its timeline (which does not
depend on the observation noise) is checked on the default run, and every outcome is
checked as a rate over random seeds (docs/studies/sbss/ measured 98/100 runs with both GEO
objects decided correctly by every sensor that observed them, completion criterion 0.02,
10 s steps), never on one chosen seed.
"""

from __future__ import annotations

import numpy as np
import pytest

from ssa.scenario import load_scenario
from ssa.sim.build import build_world
from ssa.sim.loop import simulate
from ssa.sim.summary import format_summary, object_statuses

HOUR = 3600.0


@pytest.fixture(scope="module")
def default_run():
    world, _ = build_world(load_scenario("sbss-paper"))
    return world, simulate(world)


def test_the_default_is_the_completion_criterion_at_10_s_with_a_plain_random_seed():
    s = load_scenario("sbss-paper")
    assert s.decision.completion_entropy == 0.02 and s.simulation.step_s == 10.0 and s.simulation.seed == 0


def test_space_sensor_sees_the_F_object_only_hours_into_the_run(default_run):
    world, res = default_run
    o2 = res.outcomes[1]
    assert o2.label == 1
    assert 3.0 * HOUR <= o2.first_view_s <= 5.0 * HOUR  # Wang (2011): 3 h 50 min


def test_summary_states_this_run_only(default_run):
    world, res = default_run
    text = format_summary(world, res)
    assert "GEO objects decided correctly by every sensor that observed their cell: " in text
    assert "off-GEO objects decided correctly at their final cell by every observer: " in text


@pytest.fixture(scope="module")
def many_seeds():
    from ssa.study import Engine, run_study

    return run_study(load_scenario("sbss-paper"), 20, engine=Engine.process(2), master_seed=2027).table


@pytest.mark.slow
@pytest.mark.xdist_group("sbss_paper_seeds")  # one worker computes many_seeds once
def test_geo_objects_end_correct_by_every_observer_in_nearly_every_seed(many_seeds):
    ok = int(np.nansum(many_seeds["geo_all_final_correct"]))
    # measured 98/100 (Wilson 95 %: 0.93-0.99); 17/20 or fewer has probability < 1 % at a rate of 0.95
    assert ok >= 18, ok


@pytest.mark.slow
@pytest.mark.xdist_group("sbss_paper_seeds")  # one worker computes many_seeds once
def test_the_G_object_is_decided_correctly_within_the_first_hour_in_every_seed(many_seeds):
    t = np.asarray(many_seeds["o1_first_correct_s"], dtype=float)
    assert np.all(t <= HOUR), t


@pytest.mark.slow
@pytest.mark.xdist_group("sbss_paper_seeds")  # one worker computes many_seeds once
def test_off_geo_objects_show_the_degradation_of_the_identity_model(many_seeds):
    ok = np.nansum(many_seeds["o3_final_correct"]) + np.nansum(many_seeds["o4_final_correct"])
    assert ok <= 0.25 * 2 * len(many_seeds), ok  # they mostly end wrong or undecided at their final cell


@pytest.mark.slow
@pytest.mark.xdist_group("sbss_paper_seeds")  # one worker computes many_seeds once
def test_the_timeline_is_geometry_not_noise():
    """O2 is first seen 3-5 h in whatever the random seed (the views do not depend on the looks)."""
    base = load_scenario("sbss-paper").with_overrides(duration_s=6 * HOUR)
    for seed in (1, 5, 9):
        world, _ = build_world(base.with_overrides(seed=seed))
        res = simulate(world)
        assert 3 * HOUR <= res.outcomes[1].first_view_s <= 5 * HOUR
