"""Simulator speed: sbss-paper with and without recording, geo-belt, and scale.

Figures:
- sbss-paper, 2 sidereal days at 60 s and at 10 s steps, unrecorded and recorded; the
  ratio recorded / unrecorded (goal <= 1.5x) and the 10 s run's wall time (goal <= 60 s).
- geo-belt: steps per second, and peak memory (max RSS of a fresh process) for 1 hour
  and for 2 days of simulated time (goal: within 10% of each other).
- scale: 1e5 cells x 64 sensors x 1e4 objects, steps per second unrecorded (goal >= 2),
  and with search and track on (goal >= 1).
- leo-meo-mix (1 sidereal day at 60 s), search and track on, unrecorded: the per-step cost
  of a small tracked run (tens of tracks: Python and numpy call overhead, not arithmetic),
  against the same run with tracking off.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._timing import Result

REPO = Path(__file__).resolve().parent.parent


def _run_leo(tracking: bool) -> tuple[float, int]:
    from ssa.scenario import load_scenario, scenario_with
    from ssa.sim.build import build_world
    from ssa.sim.loop import simulate

    sc = load_scenario("leo-meo-mix")
    if tracking:
        sc = scenario_with(sc, {"tracking.enabled": True})
    world, _ = build_world(sc)
    t0 = time.perf_counter()
    simulate(world)
    return time.perf_counter() - t0, world.n_steps


def _run_sbss(step_s: float, record: bool, duration: float | None = None) -> tuple[float, int]:
    from ssa.sim.build import build_world
    from ssa.io.writer import Recorder
    from ssa.scenario import load_scenario
    from ssa.sim.loop import simulate

    sc = load_scenario("sbss-paper").with_overrides(step_s=step_s, duration_s=duration)
    world, run = build_world(sc)
    t0 = time.perf_counter()
    if record:
        with tempfile.TemporaryDirectory() as d:
            rec = Recorder(Path(d) / "b.mcap", run, flush_seconds=world.flush_seconds)
            res = simulate(world, record=rec)
            rec.close(outcomes=res.outcomes)
    else:
        simulate(world)
    return time.perf_counter() - t0, world.n_steps


_MEM_SCRIPT = """
import json, resource, sys, time
from ssa.sim.build import build_world
from ssa.scenario import load_scenario
from ssa.sim.loop import simulate
sc = load_scenario("geo-belt").with_overrides(duration_s=float(sys.argv[1]))
world, _ = build_world(sc)
t0 = time.perf_counter()
res = simulate(world)
wall = time.perf_counter() - t0
print(json.dumps({"steps": world.n_steps, "wall": wall,
                  "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
"""


def _geo_belt(duration_s: float) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEM_SCRIPT, str(duration_s)], cwd=REPO, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def scale_world(n_rings=100, n_sectors=1000, n_sensors=64, n_objects=10_000, seed=0):
    """A large synthetic world: 1e5 cells, 64 sensors (half ground, half space), 1e4 objects."""
    from orbits.constants import R_EARTH, R_GEO
    from orbits.ground import GroundSites
    from orbits.population import OrbitPopulation
    from sensors.likelihood import SEED_TERNARY_LIKELIHOOD
    from ssa.core.policy import SequentialPolicy
    from ssa.core.grid import PolarGrid
    from ssa.sim.world import SensorSet, World

    rng = np.random.default_rng(seed)
    grid = PolarGrid.uniform(n_rings, n_sectors, r_max=R_GEO + 8000.0)
    n_g = n_sensors // 2
    n_s = n_sensors - n_g
    a = rng.uniform(8000.0, R_GEO, n_objects)
    e = rng.uniform(0.0, 0.2, n_objects)
    e = np.minimum(e, 1.0 - (R_EARTH + 200.0) / a)
    objects = OrbitPopulation(a, e, rng.uniform(0, 2 * np.pi, n_objects), rng.uniform(0, 2 * np.pi, n_objects))
    a_s = rng.uniform(10000.0, 40000.0, n_s)
    space = OrbitPopulation(a_s, np.full(n_s, 0.1), rng.uniform(0, 2 * np.pi, n_s), rng.uniform(0, 2 * np.pi, n_s))
    ground = GroundSites(np.linspace(0, 2 * np.pi, n_g, endpoint=False), np.zeros(n_g))
    kinds = ("ground",) * n_g + ("space",) * n_s
    sensors = SensorSet(
        ids=np.arange(1, n_sensors + 1), kinds=kinds, names=tuple(f"s{i}" for i in range(n_sensors)),
        max_range=np.where(np.arange(n_sensors) < n_g, 40000.0, 15000.0),
        max_half_angle=np.where(np.arange(n_sensors) < n_g, np.radians(60.0), np.pi),
        comm_range=np.full(n_sensors, 20000.0), comm_half_angle=np.full(n_sensors, np.radians(80.0)),
        occulting_radius=np.full(n_sensors, R_EARTH),
        likelihood=np.broadcast_to(SEED_TERNARY_LIKELIHOOD, (n_sensors, 3, 3)).copy(),
        space_index=np.arange(n_g, n_sensors), ground_index=np.arange(n_g),
        space_orbits=space, ground_sites=ground,
    )
    return World(grid=grid, prior=np.tile([0.7, 0.1, 0.2], (grid.n_cells, 1)), object_ids=np.arange(n_objects),
                 object_labels=rng.integers(1, 3, n_objects).astype(np.int8), objects=objects, sensors=sensors,
                 policy=SequentialPolicy(gamma=0.05), theta0=0.0, epoch_ns=0, step_s=60.0, n_steps=10, seed=seed)


def _scale(steps: int) -> float:
    from ssa.sim.loop import Simulation

    sim = Simulation(scale_world())
    sim.step()  # warm-up (compilation, first touch)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return steps / (time.perf_counter() - t0)


def _scale_tracking(warm: int, steps: int, keplerian: bool = False) -> tuple[float, int]:
    """Steps per second of the scale world with search and track on (unlimited looks;
    ground radars, angles-only space sensors), after ``warm`` steps in which the tracks
    are started; with ``keplerian``, on maps predicted by the Keplerian-advection
    transition; returns (steps/s, tracks held)."""
    import dataclasses

    from ssa.core.transition import make_transition
    from ssa.sim.loop import Simulation
    from ssa.track.config import TrackingParams

    w = scale_world()
    S = len(w.sensors)
    ground = np.array([k == "ground" for k in w.sensors.kinds])
    tp = TrackingParams(enabled=True, budget=np.full(S, -1), sigma_range=np.where(ground, 0.05, np.inf),
                        sigma_bearing=np.where(ground, 5e-4, 2e-5))
    model = make_transition("keplerian-advection", w.grid, w.step_s, prior=w.prior) if keplerian else None
    sim = Simulation(dataclasses.replace(w, tracking=tp, n_steps=warm + steps, transition_model=model))
    for _ in range(warm):
        sim.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return steps / (time.perf_counter() - t0), len(sim.tracker.tracks)


def run(quick: bool) -> list[Result]:
    out = []
    _run_sbss(60.0, False, duration=3600.0)  # warm-up: numba caches, imports
    _run_sbss(60.0, True, duration=3600.0)  # and the recorder (protobuf classes, mcap, zstd)
    for step in (60.0,) if quick else (60.0, 10.0):
        # interleaved, best of a few rounds: single runs swing by +-30 % on a shared machine
        rounds = 3 if step == 60.0 else 2  # the 10 s ratio sits near its goal: one round is too noisy
        plain = rec = float("inf")
        for _ in range(rounds):
            p, n = _run_sbss(step, False)
            r, _ = _run_sbss(step, True)
            plain, rec = min(plain, p), min(rec, r)
        out.append(Result(f"sbss-paper {step:g} s steps ({n} steps), unrecorded", plain, "s",
                          goal="<= 60 s" if step == 10.0 else "", met=(plain <= 60.0) if step == 10.0 else None,
                          note=f"{plain / n * 1e3:.3f} ms/step"))
        out.append(Result(f"sbss-paper {step:g} s steps, recorded", rec, "s", baseline=plain,
                          baseline_name="same run unrecorded", goal="recorded/unrecorded <= 1.5x",
                          met=rec / plain <= 1.5, note=f"recorded / unrecorded = {rec / plain:.2f}x"))
    short = _geo_belt(3600.0)
    out.append(Result("geo-belt steps per second (1 h)", short["steps"] / short["wall"], "steps/s"))
    if not quick:
        long = _geo_belt(2 * 86164.1)
        out.append(Result("geo-belt steps per second (2 days)", long["steps"] / long["wall"], "steps/s"))
        ratio = long["maxrss_mb"] / short["maxrss_mb"]
        out.append(Result("geo-belt peak memory, 2 days", long["maxrss_mb"], "MB", baseline=short["maxrss_mb"],
                          baseline_name="geo-belt peak memory, 1 h", goal="within 10%",
                          met=abs(ratio - 1.0) <= 0.10, note=f"2 days / 1 h = {ratio:.3f}"))
    _run_leo(True)  # warm-up: the tracker's kernels
    plain = tracked = float("inf")
    for _ in range(1 if quick else 3):
        p, n = _run_leo(False)
        t, _ = _run_leo(True)
        plain, tracked = min(plain, p), min(tracked, t)
    out.append(Result(f"leo-meo-mix 1 sidereal day ({n} steps), search and track on, unrecorded", tracked, "s",
                      baseline=plain, baseline_name="same run, tracking off",
                      note=f"{tracked / n * 1e3:.2f} ms/step; tracking off {plain / n * 1e3:.2f} ms/step"))
    sps = _scale(3 if quick else 8)
    out.append(Result("scale 1e5 cells x 64 sensors x 1e4 objects, unrecorded", sps, "steps/s",
                      goal=">= 2 steps/s", met=sps >= 2.0))
    tps, n_tracks = _scale_tracking(4 if quick else 10, 3 if quick else 8)
    out.append(Result("scale, search and track on, unrecorded", tps, "steps/s", goal=">= 1 step/s", met=tps >= 1.0,
                      note=f"{n_tracks} tracks held (started in the first steps); tracking off: {sps:.2f} steps/s"))
    kps, k_tracks = _scale_tracking(4 if quick else 10, 3 if quick else 8, keplerian=True)
    out.append(Result("scale, search and track on the Keplerian-advection map, unrecorded", kps, "steps/s",
                      baseline=tps, baseline_name="scale, search and track on, unrecorded",
                      note=f"{k_tracks} tracks held: the map's search finds more objects"))
    return out
