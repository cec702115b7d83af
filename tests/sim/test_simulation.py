"""The simulation loop: truth rule, fusion, determinism, recordings read back with plain mcap."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from orbits.constants import R_EARTH, R_GEO
from orbits.ground import GroundSites
from orbits.population import OrbitPopulation
from sensors.likelihood import SEED_TERNARY_LIKELIHOOD
from ssa.sim.build import build_world
from ssa.core.policy import FixedSamplePolicy, SequentialPolicy
from ssa.core.grid import PolarGrid
from ssa.io.writer import Recorder, rebuild_belief
from ssa.scenario import load_scenario
from ssa.core.outcomes import truth_of_cells
from ssa.sim.loop import Simulation, simulate
from ssa.sim.world import SensorSet, World, n_steps_for

DATA = Path(__file__).resolve().parents[1] / "data"


# -- truth of cells --------------------------------------------------------------------


def test_truth_rule_lowest_id_wins_and_counts_shared_cells():
    cells = np.array([3, 3, 5, -1, 3, 7, 7])
    ids = np.array([9, 2, 4, 1, 5, 8, 6])
    labels = np.array([1, 2, 1, 2, 1, 2, 1])
    truth, shared = truth_of_cells(cells, ids, labels, n_cells=10)
    expected = np.zeros(10, dtype=np.int8)
    expected[3] = 2  # ids 9, 2, 5 share cell 3: id 2 (G) decides
    expected[5] = 1
    expected[7] = 1  # ids 8 (G) and 6 (F): id 6 decides
    assert truth.tolist() == expected.tolist()
    assert shared == 2  # cells 3 and 7; the object outside (-1) is ignored


def test_truth_rule_no_objects():
    truth, shared = truth_of_cells(np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, np.int64), 4)
    assert truth.tolist() == [0, 0, 0, 0] and shared == 0


def test_step_count_covers_the_duration():
    assert n_steps_for(172328.2, 10.0) == 17234  # the 2-sidereal-day run at 10 s
    assert n_steps_for(120.0, 60.0) == 3  # t = 0, 60, 120
    assert n_steps_for(100.0, 60.0) == 3  # t = 0, 60, 120 (first step at or after the end)


# -- fusion on a hand-built world ---------------------------------------------------------


def _two_ground_world(comm_range: float, policy=None, seed=3, n_steps=5):
    """Two Earth-fixed sensors 10 deg apart on 3,000 km masts (so the Earth does not block
    their link), looking at the same GEO band cells; one GEO object."""
    grid = PolarGrid(np.array([R_EARTH, 30000.0, 40000.0, 45000.0]), 12)
    lik = np.stack([SEED_TERNARY_LIKELIHOOD, SEED_TERNARY_LIKELIHOOD])
    sensors = SensorSet(
        ids=np.array([10, 20]), kinds=("ground", "ground"), names=("a", "b"),
        max_range=np.array([45000.0, 45000.0]), max_half_angle=np.radians([60.0, 60.0]),
        comm_range=np.array([comm_range, comm_range]), comm_half_angle=np.radians([180.0, 180.0]),  # omnidirectional antennas
        occulting_radius=np.array([R_EARTH, R_EARTH]), likelihood=lik,
        space_index=np.empty(0, np.int64), ground_index=np.array([0, 1]),
        ground_sites=GroundSites(np.radians([40.0, 50.0]), np.array([3000.0, 3000.0])),
    )
    objects = OrbitPopulation.from_true_anomaly(np.array([R_GEO]), np.array([0.0]), np.array([0.0]),
                                                np.radians([45.0]))
    return World(grid=grid, prior=np.tile([0.7, 0.1, 0.2], (grid.n_cells, 1)), object_ids=np.array([1]),
                 object_labels=np.array([2], np.int8), objects=objects, sensors=sensors,
                 policy=policy or FixedSamplePolicy(samples=3), theta0=0.0, epoch_ns=0, step_s=60.0,
                 n_steps=n_steps, seed=seed)


def test_linked_sensors_share_every_observation_of_the_step():
    sim = Simulation(_two_ground_world(comm_range=5000.0))
    rec = sim.step(want_record=True)
    assert rec.links.tolist() == [[10, 20]]
    a, b = rec.sensors
    assert len(a.observed) and len(b.observed)
    # each belief absorbed its own and the neighbour's observations: the two maps agree
    assert np.array_equal(a.changed_cells, b.changed_cells)
    np.testing.assert_allclose(a.changed_probs, b.changed_probs, rtol=0, atol=1e-12)
    assert rec.metrics.n_fused_step.tolist() == [len(a.observed) + len(b.observed)] * 2
    # and equals an explicit Bayes update with both sensors' observations
    from ssa.core.belief import fused_update, log_belief, probabilities

    logp = log_belief(np.tile([0.7, 0.1, 0.2], (sim.N, 1)))
    cells = np.concatenate([a.observed, b.observed])
    vals = np.concatenate([a.values, b.values])
    fused_update(logp, cells, vals, np.log(SEED_TERNARY_LIKELIHOOD))
    np.testing.assert_allclose(probabilities(logp)[a.changed_cells], a.changed_probs, atol=1e-12)


def test_unlinked_sensors_keep_their_own_observations():
    sim = Simulation(_two_ground_world(comm_range=1000.0))  # they are ~1,630 km apart
    rec = sim.step(want_record=True)
    assert rec.links.shape == (0, 2)
    for s in rec.sensors:
        assert np.array_equal(np.unique(s.observed), s.changed_cells)
    assert rec.metrics.n_fused_step.tolist() == rec.metrics.n_obs_step.tolist()


def test_fixed_sample_policy_decides_after_exactly_L_looks_per_cell():
    world = _two_ground_world(comm_range=100.0, policy=FixedSamplePolicy(samples=3), n_steps=3)
    sim = Simulation(world)
    for k in range(3):
        sim.step()
        looked = sim.n_obs > 0
        assert not sim.decided[looked & (sim.n_obs < 3)].any()
    assert sim.decided[sim.n_obs >= 3].all()


def test_geo_object_is_decided_correctly_by_sensors_that_stare_at_it():
    """The seed's rule errs at a rate set by gamma: over seeds, most decisions are right.

    With c_obs = gamma * J and J over the whole domain, a sensor that sees few cells keeps
    c_obs high and stops after a handful of looks, so a G cell ends wrong in roughly one
    decision in seven (measured 173/200 right over seeds 0-99); the first correct decision
    comes within the hour in 99/100 runs.
    """
    correct = within_hour = 0
    runs = 30
    for seed in range(runs):
        res = simulate(_two_ground_world(comm_range=1000.0, policy=SequentialPolicy(gamma=0.05), n_steps=60,
                                         seed=seed))
        (o,) = res.outcomes
        assert o.first_view_s == 0.0
        cell = res.final_object_cells[0]
        correct += int((res.final_decided[:, cell] & (res.final_decision[:, cell] == 2)).sum())
        within_hour += o.first_correct_s is not None and o.first_correct_s <= 3600.0
    assert correct >= 0.75 * 2 * runs
    assert within_hour >= 0.9 * runs


# -- determinism and recordings -------------------------------------------------------------


def test_same_seed_same_metrics_other_seed_other_observations(small_world):
    w1, _ = small_world
    a = simulate(w1)
    b = simulate(w1)
    for name in a.metrics:
        np.testing.assert_array_equal(a.metrics[name], b.metrics[name])
    w2 = dataclasses.replace(w1, seed=w1.seed + 1)
    c = simulate(w2)
    assert not all(np.array_equal(a.metrics[n], c.metrics[n]) for n in ("n_obs_total", "J"))


def _payloads(path):
    out = []
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            out.append((channel.topic, message.log_time, message.data))
    return out


def _record(tmp_path, name, world, run, flush_seconds=None):
    path = tmp_path / name
    rec = Recorder(path, run, flush_seconds=flush_seconds)
    res = simulate(world, record=rec)
    rec.close(interrupted=res.interrupted, outcomes=res.outcomes)
    return path, res


def test_recording_decodes_with_the_plain_reader(tmp_path, small_world):
    world, run = small_world
    path, res = _record(tmp_path, "a.mcap", world, run)
    counts: dict[str, int] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/ssa/truth":
                assert proto.step == (message.log_time - world.epoch_ns) // int(world.step_s * 1e9)
                assert len(proto.objects) == len(world.object_ids)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert counts["/ssa/truth"] == world.n_steps
    for topic in ("/ssa/sensors", "/ssa/links", "/ssa/belief", "/ssa/decisions", "/ssa/metrics"):
        assert counts[topic] == world.n_steps, topic
    assert counts["/ssa/domain"] == 1
    assert meta["ssa-sim"]["scenario"] == world.metadata["scenario"]
    assert meta["ssa-sim"]["seed"] == str(world.seed)
    assert meta["ssa-sim-result"]["status"] == "completed"


def test_map_rebuilt_from_keyframe_and_deltas_equals_the_simulators(tmp_path, small_world):
    world, run = small_world
    path, res = _record(tmp_path, "a.mcap", world, run)
    last = world.n_steps - 1
    assert last % world.keyframe_every != 0  # the rebuild has to apply deltas
    for i, sid in enumerate(world.sensors.ids):
        np.testing.assert_array_equal(rebuild_belief(path, int(sid), last), res.final_probabilities[i])


def test_same_seed_gives_byte_identical_payloads_other_seed_differs(tmp_path, small_world):
    world, run = small_world
    p1, _ = _record(tmp_path, "a.mcap", world, run)
    p2, _ = _record(tmp_path, "b.mcap", world, run)
    assert _payloads(p1) == _payloads(p2)
    assert p1.read_bytes() == p2.read_bytes()  # no wall-clock flushes: whole files equal
    w3, run3 = build_world(load_scenario(DATA / "scenario_small.toml").with_overrides(seed=7))
    p3, _ = _record(tmp_path, "c.mcap", w3, run3)
    sensors1 = [d for t, _, d in _payloads(p1) if t == "/ssa/sensors"]
    sensors3 = [d for t, _, d in _payloads(p3) if t == "/ssa/sensors"]
    assert sensors1 != sensors3


def test_should_stop_interrupts_cleanly(small_world):
    world, _ = small_world
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] >= 10

    res = simulate(world, should_stop=stop)
    assert res.interrupted and res.n_steps == 10
    assert res.metrics["J"].shape == (10, len(world.sensors))


def test_facade_load_and_simulate_to_a_recording(tmp_path):
    import ssa

    scenario = ssa.load_scenario(DATA / "scenario_small.toml")
    out = tmp_path / "facade.mcap"
    res = ssa.simulate(scenario, record=out)
    assert out.exists() and [p.name for p in tmp_path.iterdir()] == ["facade.mcap"]
    assert res.n_steps == scenario.simulation.n_steps
    again = ssa.simulate(DATA / "scenario_small.toml")
    np.testing.assert_array_equal(res.metrics["n_obs_total"], again.metrics["n_obs_total"])


def test_facade_refuses_an_existing_recording_or_another_extension_before_running(tmp_path):
    import ssa
    from ssa.errors import InputError

    scenario = ssa.load_scenario(DATA / "scenario_small.toml")
    old = tmp_path / "old.mcap"
    old.write_bytes(b"a user's recording")
    with pytest.raises(InputError, match=r"^record: .*old.mcap' exists"):
        ssa.simulate(scenario, record=old)
    with pytest.raises(InputError, match=r"^record: .*run.txt': expected a file name ending in .mcap"):
        ssa.simulate(scenario, record=tmp_path / "run.txt")
    assert old.read_bytes() == b"a user's recording" and sorted(p.name for p in tmp_path.iterdir()) == ["old.mcap"]
    ssa.simulate(scenario, record=old, overwrite=True)
    assert old.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_occlusion_off_sees_behind_the_earth(small_world):
    """A sensor with occlusion off (radius 0) sees a superset of its occluded field of regard."""
    world, _ = small_world
    far = dataclasses.replace(world.sensors, max_range=np.full(len(world.sensors), 1e6))  # range never limits
    world = dataclasses.replace(world, sensors=far)
    sensors_off = dataclasses.replace(far, occulting_radius=np.zeros(len(world.sensors)))
    on = Simulation(world)
    off = Simulation(dataclasses.replace(world, sensors=sensors_off))
    r_s, _ = world.sensors.positions(0.0, world.theta0)
    from orbits.earth import inertial_to_fixed

    fixed = inertial_to_fixed(r_s, world.theta0)
    fov_on, fov_off = on.fields_of_regard(fixed), off.fields_of_regard(fixed)
    assert (fov_on <= fov_off).all()
    assert (fov_off & ~fov_on).any()  # the space sensor sees cells behind the Earth only without occlusion


def test_belief_topic_alone_rebuilds_any_step(tmp_path, small_world):
    """/ssa/belief carries full maps on keyframe steps and deltas otherwise: plain reader only."""
    world, run = small_world
    path, res = _record(tmp_path, "a.mcap", world, run)
    maps = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/ssa/belief"]):
            K = msg.n_states
            for sb in msg.sensors:
                if msg.keyframe:
                    assert len(sb.probabilities) == world.grid.n_cells * K * 8
                    maps[sb.id] = np.frombuffer(sb.probabilities, "<f8").reshape(-1, K).copy()
                else:
                    assert sb.probabilities == b""
                    cells = np.frombuffer(sb.changed_cells, "<i4")
                    maps[sb.id][cells] = np.frombuffer(sb.changed_probabilities, "<f8").reshape(-1, K)
    for i, sid in enumerate(world.sensors.ids):
        np.testing.assert_array_equal(maps[int(sid)], res.final_probabilities[i])


def test_j_over_the_field_of_regard_is_the_mean_entropy_of_the_cells_in_view(small_world):
    world, _ = small_world
    world = dataclasses.replace(world, policy=SequentialPolicy(gamma=0.05, j_scope="field-of-regard"))
    sim = Simulation(world)
    for _ in range(5):
        sim.step()
    r_s, _ = world.sensors.positions(sim.k * world.step_s, world.theta0)
    from orbits.earth import inertial_to_fixed

    fov = sim.fields_of_regard(inertial_to_fixed(r_s, world.theta0 + 7.292115e-5 * sim.k * world.step_s))
    got = sim.policy_J(fov)
    for s in range(len(world.sensors)):
        cells = np.flatnonzero(fov[s])
        want = sim.H[s, cells].mean() / np.log(world.n_states) if len(cells) else 0.0
        assert got[s] == pytest.approx(want, rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(sim.J(), sim.H.sum(axis=1) / (np.log(world.n_states) * sim.N))


def test_completion_criterion_keeps_observing_until_the_cells_in_view_are_certain(small_world):
    world, _ = small_world
    plain = simulate(world)
    world = dataclasses.replace(world, policy=SequentialPolicy(gamma=0.05, completion_entropy=0.02))
    sim = Simulation(world)
    for k in range(world.n_steps):
        fov = sim.fields_of_regard(sim.propagate(k * world.step_s).sensor_fixed)
        unfinished = fov & (sim.H > 0.02)  # before this step's looks
        rec = sim.step(want_record=True)
        for s, part in enumerate(rec.sensors):
            assert set(np.flatnonzero(unfinished[s])) <= set(part.observed.tolist())
    assert sim.n_obs_total.sum() > plain.metrics["n_obs_total"][-1].sum()


@pytest.mark.parametrize("transition", ["identity", "keplerian-advection"])
def test_summary_explains_its_columns_and_names_the_transition_that_ran(transition):
    from ssa.scenario import scenario_with
    from ssa.sim.summary import format_summary

    s = scenario_with(load_scenario("sbss-paper"), {"belief.transition": transition,
                                                    "simulation.duration_s": 1800.0})
    world, _ = build_world(s)
    text = format_summary(world, simulate(world))
    assert "J: mean cell entropy / ln 3" in text and "missed / false / misclassified" in text
    assert f"({transition} transition" in text
    assert "the seed" not in text
