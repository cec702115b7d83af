"""Search and track in the loop: invariants, the recording, the occupancy moves, budgets,
and the seed's system left untouched when tracking is off."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from ssa.core.belief import log_belief, probabilities
from ssa.io.writer import Recorder
from ssa.scenario import load_scenario, scenario_with
from ssa.sim.build import build_world
from ssa.sim.loop import Simulation, simulate
from orbits.earth import fixed_to_inertial
from ssa.track.values import miss_above, scaled_covariance
from ssa.track.tracks import CONFIRMED, LOST, TENTATIVE, TrackTable, confirm

TWO_HOURS = {"simulation.duration_s": 7200.0}


def _world(name="leo-meo-mix", **over):
    return build_world(scenario_with(load_scenario(name), {**TWO_HOURS, **over}), command_line="test")


def _record(tmp_path, world, run, name="r.mcap"):
    path = tmp_path / name
    with Recorder(path, run, flush_seconds=None) as rec:
        res = simulate(world, record=rec)
        rec.close(outcomes=res.outcomes)
    return path, res


def _messages(path):
    """topic -> list of raw message bytes, read with the plain mcap reader."""
    out = {}
    with open(path, "rb") as fh:
        for _, channel, msg in make_reader(fh).iter_messages():
            out.setdefault(channel.topic, []).append(msg.data)
    return out


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    world, run = _world(**{"tracking.enabled": True})
    path, res = _record(tmp_path_factory.mktemp("trk"), world, run)
    return world, path, res


def test_tracking_off_changes_nothing(tmp_path):
    """A [tracking] table that turns nothing on gives the same messages as no table, and no
    tracking channel (the metadata's scenario text is the only difference)."""
    w0, r0 = _world()
    w1, r1 = _world(**{"tracking.enabled": False})
    assert w0.tracking is None and w1.tracking is None
    m0 = _messages(_record(tmp_path, w0, r0, "a.mcap")[0])
    m1 = _messages(_record(tmp_path, w1, r1, "b.mcap")[0])
    assert set(m0) == set(m1) and "/ssa/tracks" not in m0 and "/ssa/measurements" not in m0
    for topic in m0:
        if topic != "/ssa/summary":
            assert m0[topic] == m1[topic], topic


def test_recording_has_tracking_topics(tracked):
    world, path, res = tracked
    S = len(world.sensors)
    n_tracks = 0
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        steps = {"/ssa/tracks": 0, "/ssa/measurements": 0}
        for _, ch, _, msg in reader.iter_decoded_messages(topics=list(steps)):
            steps[ch.topic] += 1
            assert len(msg.sensors) == S
            if ch.topic == "/ssa/tracks":
                assert len(np.frombuffer(msg.custody, "u1")) == len(world.object_ids)
                for s in msg.sensors:
                    ids = np.frombuffer(s.track_ids, "<i4")
                    T = len(ids)
                    n_tracks += T
                    assert len(np.unique(ids)) == T
                    assert set(np.frombuffer(s.status, "u1")) <= {TENTATIVE, CONFIRMED, LOST}
                    assert np.frombuffer(s.state, "<f8").size == 4 * T
                    P = np.frombuffer(s.covariance, "<f8").reshape(T, 4, 4)
                    assert np.allclose(P, np.swapaxes(P, 1, 2))
                    assert np.all(np.linalg.eigvalsh(P) > 0)
            else:
                for s in msg.sensors:
                    M = len(np.frombuffer(s.cells, "<i4"))
                    assert len(np.frombuffer(s.bearing_rad, "<f8")) == M
                    b = np.frombuffer(s.bearing_rad, "<f8")
                    assert np.all((b > -math.pi - 1e-12) & (b <= math.pi + 1e-12))
                    r = np.frombuffer(s.range_km, "<f8")
                    assert np.all(np.isnan(r)) if math.isinf(s.range_sigma_km) else np.all(r > 0)
    assert steps["/ssa/tracks"] == steps["/ssa/measurements"] == res.n_steps
    assert n_tracks > 0


def test_same_seed_same_tracking_recording(tracked, tmp_path):
    world, path, _ = tracked
    _, run = _world(**{"tracking.enabled": True})
    again, _ = _record(tmp_path, world, run)
    a, b = _messages(path), _messages(again)
    for topic in ("/ssa/tracks", "/ssa/measurements", "/ssa/decisions", "/ssa/belief"):
        assert hashlib.sha256(b"".join(a[topic])).digest() == hashlib.sha256(b"".join(b[topic])).digest()


def test_tracks_follow_their_objects(tracked):
    """Confirmed tracks hold their objects: against the truth read back from the recording,
    the typical track is consistent (median position d^2 within twice chi2(2)'s median,
    1.39) and >= 85 % of track-steps lie inside the track's own 3-sigma ellipse. A
    consistent filter alone would give 99.7 %; measured here ~0.88-0.90: tracks that took
    another object's measurement in a shared cell, and angles-only starts placed in a
    crossed cell, sit outside (docs/tracking.md)."""
    _, path, _ = tracked
    truth, d2 = {}, []
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, _, msg in reader.iter_decoded_messages(topics=["/ssa/truth", "/ssa/tracks"]):
            if ch.topic == "/ssa/truth":
                truth = {o.id: np.array([o.x_km, o.y_km]) for o in msg.objects}
                continue
            for s in msg.sensors:
                obj = np.frombuffer(s.object_ids, "<i4")
                ok = (np.frombuffer(s.status, "u1") == CONFIRMED) & (obj >= 0)
                x = np.frombuffer(s.state, "<f8").reshape(-1, 4)[ok]
                P = np.frombuffer(s.covariance, "<f8").reshape(-1, 4, 4)[ok]
                for xi, Pi, o in zip(x, P, obj[ok]):
                    e = xi[:2] - truth[int(o)]
                    d2.append(e @ np.linalg.solve(Pi[:2, :2], e))
    d2 = np.array(d2)
    assert len(d2) > 100
    assert np.median(d2) <= 2 * 1.386
    assert np.mean(d2 <= 11.83) >= 0.85
@pytest.mark.parametrize("budget", [1, 2, 5])
def test_budget_bounds_every_sensor_every_step(budget):
    world, _ = _world(**{"tracking.enabled": True, "tracking.looks_per_step": budget})
    res = simulate(world)
    tr = res.extra["tracking"]
    looks = tr["search_looks"] + tr["track_looks"]
    assert looks.max() <= budget
    assert np.array_equal(tr["search_looks"], res.metrics["n_obs_step"].astype(np.int64))
    assert looks.sum() > 0


@pytest.mark.parametrize("allocation", ["risk", "round-robin"])
def test_budget_without_tracking(allocation):
    """A budget alone limits the search looks; no track is started."""
    world, _ = _world(**{"tracking.looks_per_step": 3, "tracking.allocation": allocation})
    assert world.tracking is not None and not world.tracking.enabled
    res = simulate(world)
    assert res.metrics["n_obs_step"].max() <= 3
    assert res.extra["tracking"]["n_tracks"].sum() == 0


@pytest.mark.parametrize("override", [
    {"sensors[0].measurement.range_sigma_km": 1e-5}, {"sensors[0].measurement.range_sigma_km": 100.0},
    {"sensors[3].measurement.bearing_sigma_deg": 1e-6}, {"sensors[0].measurement.bearing_sigma_deg": 1e-6},
    {"tracking.velocity_sigma_frac": 1e-3}, {"tracking.epsilon_km": 1e-3}, {"tracking.kappa": 1e6},
])
def test_the_schema_limits_of_the_tracker_run(override):
    """Each end of the noise and tracker ranges the scenario accepts (docs/scenario.md) runs
    a tracked leo-meo-mix for two hours without an error or a RuntimeWarning (errors here,
    pyproject); just beyond them the filter's covariances lost positive definiteness."""
    world, _ = _world(**{"tracking.enabled": True, **override})
    res = simulate(world)
    assert res.extra["tracking"]["n_measurements"].sum() > 0
    with pytest.raises(Exception, match="expected"):
        key, value = next(iter(override.items()))
        scenario_with(load_scenario("leo-meo-mix"), {"tracking.enabled": True, key: value * 10 if value >= 1
                                                     else value / 10})


def _fake_track(sim, sensor, cell, status=CONFIRMED):
    """A track of ``sensor`` standing at the centroid of ``cell`` at t = 0 (moves with the
    inertial frame, so the Earth-fixed cell it is predicted in changes as the Earth turns)."""
    w = sim.world
    r = w.grid.centroids[cell][None, :]
    speed = math.sqrt(398600.4418 / np.hypot(*r[0]))
    v = np.array([[-r[0, 1], r[0, 0]]]) / np.hypot(*r[0]) * speed
    tr = TrackTable.new(1, np.array([sensor]), np.hstack([r, v]), np.eye(4)[None] * 1e-6, np.array([-1]),
                        np.array([cell]), 0.0)
    tr.status[:] = status
    tr.hits[:] = 10
    return tr


def test_confirmed_track_carries_occupancy_and_leaves_the_prior():
    world, _ = _world(**{"tracking.enabled": True, "simulation.step_s": 600.0})
    sim = Simulation(world)
    sim.step()
    cell = int(np.flatnonzero(world.grid.r_inner < 8000.0)[0])  # a LEO ring cell: it leaves in 600 s
    sim.tracker.tracks = _fake_track(sim, 0, cell)
    marked = np.log(np.array([0.01, 0.98, 0.01]))
    sim.logp[cell] = marked
    kin = sim.propagate(sim.k * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    new_cell = int(sim.tracker.tracks.cell[0])
    assert new_cell != cell and new_cell >= 0
    assert set(changed.tolist()) == {cell, new_cell}
    assert np.allclose(probabilities(sim.logp[new_cell][None])[0], np.exp(marked))
    assert np.allclose(sim.logp[cell], log_belief(world.prior)[cell])


def test_lost_confirmed_track_reopens_its_cell():
    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    sim.step()
    cell = 5
    tr = _fake_track(sim, 1, cell, status=LOST)
    sim.tracker.tracks = tr
    sim.logp[world.grid.n_cells + cell] = np.log(np.array([0.01, 0.01, 0.98]))
    kin = sim.propagate(sim.k * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    assert len(sim.tracker.tracks) == 0
    row = world.grid.n_cells + cell
    assert row in changed.tolist()
    # its cell, and the cells around its predicted position believed empty, are back at the prior
    prior = log_belief(world.prior)
    for r in changed:
        assert np.allclose(sim.logp[r], prior[r % world.grid.n_cells])


def test_tentative_track_moves_occupancy_too():
    """A track starts only in a cell decided to hold its object: tentative or confirmed,
    its occupancy moves with it."""
    world, _ = _world(**{"tracking.enabled": True, "simulation.step_s": 600.0})
    sim = Simulation(world)
    sim.step()
    cell = int(np.flatnonzero(world.grid.r_inner < 8000.0)[0])
    sim.tracker.tracks = _fake_track(sim, 0, cell, status=TENTATIVE)
    sim.logp[cell] = np.log(np.array([0.02, 0.03, 0.95]))
    kin = sim.propagate(sim.k * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    new_cell = int(sim.tracker.tracks.cell[0])
    assert set(changed.tolist()) == {cell, new_cell}
    assert probabilities(sim.logp[new_cell][None])[0, 2] == pytest.approx(0.95)


def test_track_leaving_the_domain_takes_its_belief_along_and_puts_it_back_on_return():
    """A holding track predicted outside the domain leaves the prior in its cell and keeps the
    belief; back inside with its position known, it puts the belief into its predicted cell."""
    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    sim.step()
    g = world.grid
    cell = int(np.flatnonzero(g.r_outer == g.r_outer.max())[0])  # a cell of the outer ring
    tr = _fake_track(sim, 0, cell)
    u = tr.x[0, :2] / np.hypot(*tr.x[0, :2])
    # 50 km inside the outer edge, 3 km/s outwards (a bound orbit: escape speed there is
    # 4.3 km/s): out of the domain in one step
    tr.x[0] = np.r_[(g.r_outer.max() - 50.0) * u, 3.0 * u]
    tr.anchor(0, 0.0)  # the state a predict starts from
    sim.tracker.tracks = tr
    marked = np.log(np.array([0.01, 0.98, 0.01]))
    sim.logp[cell] = marked
    kin = sim.propagate(sim.k * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    t = sim.tracker.tracks
    assert t.cell[0] == -1 and not t.holds[0] and t.status[0] == CONFIRMED
    assert changed.tolist() == [cell] and np.allclose(sim.logp[cell], log_belief(world.prior)[cell])
    assert np.allclose(t.belief[0], marked)
    # back inside, at rest at a LEO cell's centroid with a tight covariance (it falls ~14 km in
    # the predict's step and stays in that cell): the belief goes there
    back = int(np.flatnonzero(g.r_inner < 8000.0)[3])
    sim.k += 1
    kin = sim.propagate(sim.k * world.step_s)
    t.x[0] = np.r_[fixed_to_inertial(g.centroids[back][None], kin.theta)[0], 0.0, 0.0]
    t.anchor(0, (sim.k - 1) * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    t = sim.tracker.tracks
    assert t.holds[0] and t.cell[0] == back and changed.tolist() == [back]
    assert np.allclose(probabilities(sim.logp[back][None])[0], np.exp(marked))


def test_a_track_whose_estimate_escapes_is_lost_and_dropped():
    """A tentative track out of every sensor's view counts no misses; one whose estimate is no
    longer an Earth orbit the domain can hold (an open orbit, or a position spread wider than
    the domain) is lost at the next predict, unpredicted, and dropped at the one after, its
    cell back at the prior; the others go on."""
    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    sim.step()
    g = world.grid
    cells = np.flatnonzero(g.r_inner < 8000.0)[[0, 5, 9]]
    parts = [_fake_track(sim, 0, int(c), status=TENTATIVE) for c in cells]
    x = np.concatenate([p.x for p in parts])
    P = np.concatenate([p.P for p in parts])
    x[0, 2:] *= 1.5  # 1.5 x circular speed > sqrt(2) x: an open orbit
    P[1] = np.diag([2e9, 2e9, 1.0, 1.0])  # spread sqrt(trace) 63,000 km: beyond the domain's 44,164 km
    tr = TrackTable.new(1, np.zeros(3, np.int64), x, P, np.full(3, -1), cells, 0.0)
    sim.tracker.tracks = tr
    for c in cells:
        sim.logp[c] = np.log(np.array([0.02, 0.03, 0.95]))
    kin = sim.propagate(sim.k * world.step_s)
    sim.tracker.predict(kin, sim.logp, sim.k)
    t = sim.tracker.tracks
    assert t.status.tolist() == [LOST, LOST, TENTATIVE]
    assert np.array_equal(t.x[:2], x[:2]) and t.cell[:2].tolist() == cells[:2].tolist()
    sim.k += 1
    kin = sim.propagate(sim.k * world.step_s)
    changed = sim.tracker.predict(kin, sim.logp, sim.k)
    assert sim.tracker.tracks.ids.tolist() == [3]
    prior = log_belief(world.prior)
    for c in cells[:2]:
        assert c in changed.tolist() and np.allclose(sim.logp[c], prior[c])


def test_a_coasting_track_is_predicted_from_its_last_update_in_one_transform():
    """Thirty predicts without an update give what one unscented transform over the thirty
    steps from the last update gives (tests/track/test_consistency.py: step-by-step refits grow
    over-confident over a coast); an update re-anchors the track at its time."""
    from ssa.track.ukf import ukf_predict

    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    sim.step()
    cell = int(np.flatnonzero(world.grid.r_inner < 8000.0)[0])
    tr = _fake_track(sim, 0, cell)
    tr.P = tr.P_u = np.diag([100.0, 100.0, 1e-4, 1e-4])[None] + 0.0  # 10 km, 10 m/s: known in its cell
    x_u, P_u = tr.x_u.copy(), tr.P_u.copy()
    sim.tracker.tracks = tr
    for _ in range(30):
        kin = sim.propagate(sim.k * world.step_s)
        sim.tracker.predict(kin, sim.logp, sim.k)
        sim.k += 1
    x30, P30 = ukf_predict(x_u, P_u, 30 * world.step_s, sim.tracker.ukf)
    t = sim.tracker.tracks
    assert t.status[0] == CONFIRMED and len(t) == 1
    np.testing.assert_allclose(t.x, x30, rtol=1e-12)
    np.testing.assert_allclose(t.P, P30, rtol=1e-9)
    assert t.t_u[0] == 0.0 and np.array_equal(t.x_u, x_u)
    # in a run: a track with a new hit at a step is anchored at that step's time with its state
    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    hits = {}
    anchored = 0
    for _ in range(120):
        rec = sim.step(want_record=True)
        t = sim.tracker.tracks
        for j, i in enumerate(t.ids.tolist()):
            if t.hits[j] > hits.get(i, 1):
                assert t.t_u[j] == rec.t_s and np.array_equal(t.x_u[j], t.x[j]) and np.array_equal(t.P_u[j], t.P[j])
                anchored += 1
            hits[i] = int(t.hits[j])
    assert anchored > 0


def test_confirmation_waits_for_a_known_position():
    """M hits confirm a tentative track only once P(error > epsilon) <= lost_probability: a
    track confirmed while it does not know its cell would be lost at the next predict."""
    status = np.full(4, TENTATIVE, np.uint8)
    hits = np.array([3, 3, 2, 5])
    known = np.array([True, False, True, True])
    assert confirm(status, hits, 3, known).tolist() == [CONFIRMED, TENTATIVE, TENTATIVE, CONFIRMED]
    assert confirm(status, hits, 3).tolist() == [CONFIRMED, CONFIRMED, TENTATIVE, CONFIRMED]
    # in the loop: no confirmed track is wider than its tolerance when it is confirmed
    world, _ = _world(**{"tracking.enabled": True})
    sim = Simulation(world)
    seen = 0
    for _ in range(world.n_steps):
        before = sim.tracker.tracks.status.copy() if len(sim.tracker.tracks) else np.empty(0, np.uint8)
        ids_before = sim.tracker.tracks.ids.copy()
        sim.step()
        t = sim.tracker.tracks
        was_tentative = np.isin(t.ids, ids_before[before == TENTATIVE])
        new = was_tentative & (t.status == CONFIRMED)
        if new.any():
            eps = sim.tracker._eps(t.cell[new])
            assert not miss_above(scaled_covariance(t.P[new], eps), 1.0, world.tracking.lost_probability).any()
            seen += int(new.sum())
    assert seen > 0


def test_track_look_pays_now_or_one_orbit_ahead():
    """A track look is a candidate when it lowers the estimation risk now (scored by that
    reduction) or one orbital period ahead (scored minus its observation cost, below every
    look that pays now); a track known well enough for the whole orbit is no candidate."""
    world, _ = _world(**{"tracking.enabled": True, "tracking.look_horizon": "orbit"})
    sim = Simulation(world)
    sim.step()
    cell = int(np.flatnonzero(world.grid.r_inner < 8000.0)[0])
    one = _fake_track(sim, 0, cell)
    tr = TrackTable.new(1, np.zeros(3, np.int64), np.repeat(one.x, 3, axis=0), np.repeat(one.P, 3, axis=0),
                        -np.ones(3), np.full(3, cell), 0.0)
    tr.P = np.stack([np.diag([1e-6, 1e-6, 1e-12, 1e-12]),  # known for the whole orbit
                     np.diag([25.0, 25.0, 2.5e-3, 2.5e-3]),  # known now (5 km), lost within an orbit
                     np.diag([4e5, 4e5, 1e-4, 1e-4])])  # not known now (632 km)
    tr.status[:] = CONFIRMED
    sim.tracker.tracks = tr
    post = np.stack([np.diag([1e-6, 1e-6, 1e-12, 1e-12])] * 3)  # what a (hypothetical) perfect look leaves
    c_obs = np.full(3, 0.01)
    v, keep = sim.tracker._track_scores(np.arange(3), post, c_obs)
    assert keep.tolist() == [False, True, True]
    assert v[1] == pytest.approx(-world.tracking.kappa * 0.01)  # pays only ahead: minus its cost
    assert v[2] > 0.0  # pays now: r0 - r1 at this step
    # the seed's one-step rule (the default look_horizon = "step") keeps only the third
    world, _ = _world(**{"tracking.enabled": True})
    step = Simulation(world)
    step.step()
    step.tracker.tracks = tr
    v_step, keep_step = step.tracker._track_scores(np.arange(3), post, c_obs)
    assert keep_step.tolist() == [False, False, True] and v_step[2] == pytest.approx(v[2])


def test_docs_tracking_topics_example_runs(tracked, tmp_path, monkeypatch):
    """The /ssa/tracks example of docs/recording.md runs on a tracking recording."""
    import re
    import shutil
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "recording.md").read_text()
    example = next(b for b in re.findall(r"```python\n(.*?)```", doc, flags=re.S) if "/ssa/tracks" in b)
    shutil.copy(tracked[1], tmp_path / "tracked.mcap")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(example, "recording.md:tracks", "exec"), ns)
    assert ns["state"].shape[1:] == (4,) and ns["cov"].shape[1:] == (4, 4)


def _empty_at_sure_tracks(world, steps: int) -> tuple[int, int]:
    """Run ``steps`` steps; after every decision stage count the (sensor, cell) pairs that a
    confirmed track of the sensor holds and puts its object in beyond doubt (all of 2,000
    draws from the track's position Gaussian fall in the cell, by the grid's lookup; the
    first 40 such tracks a step), and of those the ones decided empty: (sure, empty)."""
    from orbits.constants import OMEGA_EARTH
    from orbits.earth import inertial_to_fixed

    sim = Simulation(world)
    rng = np.random.default_rng(5)
    counts = [0, 0]
    decide = sim.decide

    def checked(*a, **k):
        out = decide(*a, **k)
        t = sim.tracker.tracks
        sel = np.flatnonzero((t.status == CONFIRMED) & t.holds & (t.cell >= 0))
        if len(sel):
            theta = world.theta0 + OMEGA_EARTH * sim.k * world.step_s
            for i in sel[:40]:
                draw = rng.multivariate_normal(t.x[i, :2], t.P[i, :2, :2], 2000)
                if np.all(world.grid.cell_of(inertial_to_fixed(draw, theta)) == t.cell[i]):
                    counts[0] += 1
                    s, c = int(t.sensor[i]), int(t.cell[i])
                    counts[1] += bool(sim.decided[s, c] and sim.decision[s, c] == 0)
        return out

    sim.decide = checked
    for _ in range(steps):
        sim.step()
    return counts[0], counts[1]


def test_no_cell_is_decided_empty_where_a_confirmed_track_of_its_sensor_surely_is():
    """With ``track_evidence`` (the default) a sensor does not decide empty a cell that its
    confirmed track puts its object in beyond doubt; without it, on a map whose transition
    reopens every cell (keplerian-advection), it does (the control: the test can fail; over 3 h
    of leo-meo-mix, 313 of 6,476 such cells, and 0 of 6,057 with the evidence)."""
    over = {"tracking.enabled": True, "belief.transition": "keplerian-advection", **TWO_HOURS}
    w_on, _ = build_world(scenario_with(load_scenario("leo-meo-mix"), over))
    w_off, _ = build_world(scenario_with(load_scenario("leo-meo-mix"), {**over, "tracking.track_evidence": False}))
    sure_on, empty_on = _empty_at_sure_tracks(w_on, w_on.n_steps)
    sure_off, empty_off = _empty_at_sure_tracks(w_off, w_off.n_steps)
    assert sure_on > 1000 and sure_off > 1000
    assert empty_on == 0, f"{empty_on} of {sure_on} sure track cells decided empty"
    assert empty_off > 0, f"control: none of {sure_off} sure track cells decided empty without the evidence"
