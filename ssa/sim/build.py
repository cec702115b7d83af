"""Scenario -> :class:`~ssa.sim.world.World` (and the recording's :class:`~ssa.core.records.RunInfo`).

All unit conversion and every random population draw happens here, from the scenario's
seed: the run's seed tree is :mod:`ssa.core.seeds` (populations here, observation
generators in the loop).
"""

from __future__ import annotations

import numpy as np

from orbits.earth import earth_angle_at_epoch
from ssa.scenario.simulation import epoch_datetime
from orbits.ground import GroundSites
from orbits.population import OrbitPopulation
from ssa.core.policy import make_policy
from ssa.core.records import ObjectInfo, RunInfo, SensorInfo
from ssa.core.seeds import population_rng
from ssa.core.transition import make_transition
from ssa.sim.factories import likelihood_matrix, mean_anomaly_at_epoch, objects_at_epoch, polar_grid, prior_array
from ssa.sim.world import SensorSet, World
from ssa.track.config import TrackingParams


def _tracking(scenario) -> TrackingParams | None:
    """The runtime tracking parameters, or None when the scenario asks for neither tracks nor a budget."""
    cfg = scenario.tracking_config
    S = len(scenario.sensors)
    params = TrackingParams(
        enabled=cfg.enabled, budget=np.full(S, cfg.budget, dtype=np.int64), allocation=cfg.allocation,
        process_noise=cfg.process_noise, gate_probability=cfg.gate_probability, confirm_hits=cfg.confirm_hits,
        miss_limit=cfg.miss_limit, epsilon_km=cfg.epsilon_km, lost_probability=cfg.lost_probability,
        velocity_sigma_frac=cfg.velocity_sigma_frac, kappa=cfg.kappa, look_horizon=cfg.look_horizon,
        track_evidence=cfg.track_evidence,
        sigma_range=np.array([s.measurement_sigmas[0] for s in scenario.sensors]),
        sigma_bearing=np.array([s.measurement_sigmas[1] for s in scenario.sensors]),
    )
    return params if params.active else None


def _policy(decision):
    if decision.policy == "sequential":
        return make_policy("sequential", gamma=decision.gamma, max_obs=decision.max_obs, cost=decision.cost_matrix,
                           completion_entropy=decision.completion_entropy, j_scope=decision.j_scope or "domain")
    return make_policy("fixed-sample", samples=decision.samples)


def _sensor_set(scenario, theta0: float) -> SensorSet:
    sensors = scenario.sensors
    kinds = tuple(s.kind for s in sensors)
    space_index = np.array([i for i, k in enumerate(kinds) if k == "space"], dtype=np.int64)
    ground_index = np.array([i for i, k in enumerate(kinds) if k == "ground"], dtype=np.int64)
    space_orbits = None
    if len(space_index):
        sp = [sensors[i] for i in space_index]
        space_orbits = OrbitPopulation(
            np.array([s.a_km for s in sp]), np.array([s.e for s in sp]), np.array([s.omega for s in sp]),
            np.array([float(mean_anomaly_at_epoch(*s.anomaly, s.e, s.omega, theta0)) for s in sp]),
            min_perigee_alt=0.0,
        )
    ground_sites = None
    if len(ground_index):
        gr = [sensors[i] for i in ground_index]
        ground_sites = GroundSites(np.array([s.longitude for s in gr]), np.array([s.altitude_km for s in gr]))
    return SensorSet(
        ids=np.array([s.id for s in sensors], dtype=np.int64),
        kinds=kinds,
        names=tuple(s.display_name for s in sensors),
        max_range=np.array([s.field_of_regard.range_km for s in sensors], dtype=float),
        max_half_angle=np.array([s.field_of_regard.half_angle for s in sensors], dtype=float),
        comm_range=np.array([s.comm_region.range_km for s in sensors], dtype=float),
        comm_half_angle=np.array([s.comm_region.half_angle for s in sensors], dtype=float),
        occulting_radius=np.array([s.occulting_radius_km if s.occlusion else 0.0 for s in sensors], dtype=float),
        likelihood=np.stack([likelihood_matrix(s.likelihood) for s in sensors]),
        space_index=space_index,
        ground_index=ground_index,
        space_orbits=space_orbits,
        ground_sites=ground_sites,
    )


def build_world(scenario, *, command_line: str = "", version: str | None = None) -> tuple[World, RunInfo]:
    """Assemble the runtime world and the recording header of a validated scenario."""
    from ssa.version import __version__

    sim = scenario.simulation
    dt = epoch_datetime(sim.epoch)  # None only for a leap second, which needs astropy's Time
    theta0 = float(earth_angle_at_epoch(dt if dt is not None else sim.epoch_time))
    grid = polar_grid(scenario.domain)
    prior = prior_array(scenario)
    objs = objects_at_epoch(scenario, population_rng(sim.seed))
    M0 = objs.mean_anomaly_rad(theta0)
    objects = OrbitPopulation(objs.a_km, objs.e, objs.omega_rad, M0) if len(objs) else None
    sensors = _sensor_set(scenario, theta0)
    policy = _policy(scenario.decision)
    text = scenario.source_text if not scenario.overrides else scenario.to_toml()
    metadata = {
        "version": version or __version__,
        "seed": str(sim.seed),
        "command_line": command_line,
        "scenario": text or scenario.to_toml(),
        "scenario_name": scenario.name,
        "scenario_source": scenario.source,
        "epoch": sim.epoch,
        "transition": scenario.belief.transition,
        "policy": repr(policy),
    }
    transition_model = make_transition(scenario.belief.transition, grid, sim.step_s, **(
        {**scenario.belief.params, "prior": prior} if scenario.belief.params else {}))
    if transition_model is not None:  # identity keeps the metadata (and the recording) as before
        metadata["transition_params"] = transition_model.params_json()
    tracking = _tracking(scenario)
    if tracking is not None:  # no [tracking] (or one that changes nothing) keeps the metadata as before
        import json

        metadata["tracking"] = json.dumps(scenario.tracking_config.model_dump(), allow_nan=True)
    world = World(
        grid=grid, prior=prior, object_ids=objs.ids, object_labels=objs.labels.astype(np.int8), objects=objects,
        sensors=sensors, policy=policy, theta0=theta0, epoch_ns=sim.epoch_unix_ns, step_s=sim.step_s,
        n_steps=sim.n_steps, seed=sim.seed, keyframe_every=scenario.recording.keyframe_every,
        flush_seconds=scenario.recording.flush_seconds, transition=scenario.belief.transition,
        transition_model=transition_model, metadata=metadata, tracking=tracking,
    )
    run = RunInfo(
        metadata=metadata, epoch_ns=world.epoch_ns, step_s=world.step_s, n_steps=world.n_steps,
        n_states=world.n_states, keyframe_every=world.keyframe_every,
        r_inner_km=grid.r_inner, r_outer_km=grid.r_outer, theta_start_rad=grid.theta_start,
        theta_end_rad=grid.theta_end,
        sensors=[SensorInfo(
            id=int(sensors.ids[i]), kind=sensors.kinds[i], name=sensors.names[i],
            max_range_km=float(sensors.max_range[i]), max_half_angle_rad=float(sensors.max_half_angle[i]),
            comm_range_km=float(sensors.comm_range[i]), comm_half_angle_rad=float(sensors.comm_half_angle[i]),
            likelihood=sensors.likelihood[i], policy=policy.name,
        ) for i in range(len(sensors))],
        objects=[ObjectInfo(
            id=int(objs.ids[i]), label=int(objs.labels[i]), a_km=float(objs.a_km[i]), e=float(objs.e[i]),
            omega_rad=float(objs.omega_rad[i]), mean_anomaly_rad=float(M0[i]),
        ) for i in range(len(objs))],
        prior=prior,
        measurement_sigmas=np.stack([tracking.sigma_range, tracking.sigma_bearing], axis=1)
        if tracking is not None and tracking.enabled else None,
    )
    return world, run
