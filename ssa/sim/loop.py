"""The simulation loop: the only place that knows the order of a step.

One step, at t_k = k * step_s:

1. propagate objects and space sensors (inertial), ground sensors turn with the Earth;
2. Earth angle theta_E(t); Earth-fixed positions; the cell of every object;
3. the true state of every cell (class of the object inside; shared cells: see
   :func:`truth_of_cells`); then, after the first step and only with a non-identity
   transition model, every belief map is predicted forward (``World.transition_model``);
   With search and track on (``[tracking]``, docs/tracking.md), tracks are predicted and
   move their occupancy between cells here (``ssa.sim.tracking``);
4. each sensor's field of regard (cell centroids, ``sensors.geometry``);
5. each sensor's policy decides, per cell in its field of regard, whether to observe,
   from its own belief, with c_obs = gamma * J_i (J before this step's update); with a
   look budget, the looks (cells and track measurements) are allocated here;
6. observations sampled, each sensor with its own generator (and, with tracking, the
   range-bearing measurements of the objects in the looked cells);
7. the link graph (both sensors in each other's communication region, clear line of
   sight);
8. each sensor fuses its own and its linked neighbours' observations of this step
   (seed 2.38, 5.23; docs/design.md) in one vectorised log-space update;
9. decisions re-evaluated for every cell a sensor looked at (its field of regard) or
   whose belief changed; other cells keep their status; with tracking, measurements
   are then shared over the same links, associated, and tracks updated and started;
10. metrics against the truth at this step; per object first view and first correct
    decision;
11. record (optional).

Memory is flat in duration: no per-step maps are kept, only per-step metric scalars.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from orbits.constants import OMEGA_EARTH
from orbits.earth import inertial_to_fixed
from sensors.geometry import FieldOfRegard, links_from_reach
from sensors.observe import ObservationSampler
from ssa.core.belief import ImpossibleObservation, entropy, log_belief, probabilities, to_log_likelihood
from ssa.core.fusion import fuse_step
from ssa.core.seeds import observation_rngs
from ssa.core.outcomes import advance_first_times, error_counts, no_first_times, outcome_records, truth_of_cells
from ssa.core.records import ObjectOutcome, SensorStep, StepMetrics, StepRecord
from ssa.errors import ModelError
from ssa.sim.world import World

#: per-sensor metric names kept for every step, in ``SimulationResult.metrics``
METRIC_NAMES = (
    "J",
    "c_obs",
    "n_obs_step",
    "n_obs_total",
    "n_fused_step",
    "n_decided",
    "missed",
    "false",
    "misclassified",
)
#: the metrics that are real numbers; the others are counts (int64), as the replay reads them
FLOAT_METRICS = ("J", "c_obs")


class Kinematics(NamedTuple):
    """Where everything is at one step: t [s], theta_E [rad], inertial r [km] and v [km/s]
    of objects (No, 2) and sensors (S, 2), and Earth-fixed positions [km]."""

    t: float
    theta: float
    object_r: np.ndarray
    object_v: np.ndarray
    sensor_r: np.ndarray
    sensor_v: np.ndarray
    object_fixed: np.ndarray
    sensor_fixed: np.ndarray


@dataclass
class SimulationResult:
    """What :func:`simulate` returns: per-step metrics as arrays and per-object outcomes."""

    t_s: np.ndarray  # (T,) step times actually run [s]
    sensor_ids: np.ndarray  # (S,)
    metrics: dict[str, np.ndarray]  # name -> (T, S), see METRIC_NAMES: J, c_obs float64, counts int64
    shared_cells: np.ndarray  # (T,) cells holding more than one object
    outcomes: list[ObjectOutcome]
    interrupted: bool
    wall_time_s: float
    final_probabilities: np.ndarray  # (S, N, K)
    final_decided: np.ndarray  # (S, N) bool
    final_decision: np.ndarray  # (S, N) int8
    final_n_obs: np.ndarray  # (S, N) observations absorbed per cell (own + fused)
    final_object_cells: np.ndarray  # (No,) cell of each object at the last step (-1 outside)
    first_correct_by_sensor: np.ndarray  # (No, S) first time [s] each sensor decided the object's cell correctly, NaN never
    extra: dict = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return len(self.t_s)


def _policy_c_obs(policy, J: np.ndarray) -> np.ndarray:
    gamma = getattr(policy, "gamma", None)
    return gamma * J if gamma is not None else np.full_like(J, np.nan)


def impossible_observation(rows: np.ndarray, step: int, t: float, n_cells: int, sensors) -> ModelError:
    """The error for belief rows (flat sensor * N + cell) that an observation emptied: where,
    and what in the scenario leads there."""
    s, cell = divmod(int(rows[0]), n_cells)
    more = f" (and {len(rows) - 1} more (sensor, cell) pairs)" if len(rows) > 1 else ""
    return ModelError(
        f"step {step} (t = {t:g} s): the observations of cell {cell} fused into sensor {int(sensors.ids[s])} "
        f"({sensors.names[s]})'s map rule out every state its belief allows{more}: a likelihood with zeros "
        "(P(Y = y | X = x) = 0) met a cell whose true state the belief had ruled out (a prior of 0 for it, or "
        "earlier looks before an object moved in or out); give every likelihood entry > 0, or a prior > 0 "
        "for every state (sensors[i].likelihood, prior, prior.override)")


class Simulation:
    """Mutable state of one run of a :class:`~ssa.sim.world.World`; advance with :meth:`step`.

    Each sensor keeps its own belief map (log space), its own count of absorbed
    observations per cell and its own decisions.
    """

    def __init__(self, world: World):
        self.world = world
        grid = world.grid
        S, N, K = len(world.sensors), grid.n_cells, world.n_states
        self.S, self.N, self.K = S, N, K
        self.k = 0
        self.centroids = grid.centroids
        self.logp = log_belief(np.broadcast_to(world.prior, (S, N, K)).reshape(S * N, K))
        self.H = entropy(self.logp).reshape(S, N)
        self.H_max_total = np.log(K) * N
        self.n_obs = np.zeros((S, N), dtype=np.int64)
        self.decided = np.zeros((S, N), dtype=bool)
        self.decision = np.zeros((S, N), dtype=np.int8)
        # the policy's observe verdict per cell, valid where reviewed at the end of the last step
        self.observe_verdict = np.zeros((S, N), dtype=bool)
        self.verdict_valid = np.zeros((S, N), dtype=bool)
        self.n_obs_total = np.zeros(S, dtype=np.int64)
        self.log_likelihood = to_log_likelihood(world.sensors.likelihood)  # zeros -> -inf, no warning
        self.rngs = observation_rngs(world.seed, S)
        self.samplers = [ObservationSampler(lik_s) for lik_s in world.sensors.likelihood]
        self.last_object_cells = np.full(len(world.object_ids), -1, dtype=np.int64)
        self.times = no_first_times(len(world.object_ids), S)  # first view / first correct, ssa.core.outcomes
        # sensors sharing one likelihood matrix are evaluated by their policy in one call
        lik = world.sensors.likelihood.reshape(S, -1)
        _, group_of = np.unique(lik, axis=0, return_inverse=True)
        self._group_of = group_of.reshape(-1)
        self._lik_groups = [np.flatnonzero(self._group_of == g) for g in range(self._group_of.max() + 1)]
        # each possible linked pair once, first < second (row-major), and its sensor ids
        self._pair_rows, self._pair_cols = np.triu_indices(S, 1)
        self._pair_ids = np.stack([world.sensors.ids[self._pair_rows], world.sensors.ids[self._pair_cols]],
                                  axis=1).astype(np.int32).reshape(-1, 2)
        self._row_starts = np.arange(S + 1) * N  # flat row of each sensor's first cell, and the end
        # the sensors' limits and the cell centroids, validated and laid out once for every step
        sn = world.sensors
        self._fov = FieldOfRegard(S, sn.max_range, sn.max_half_angle, sn.occulting_radius, points=grid.centroids)
        self._reach = FieldOfRegard(S, sn.comm_range, sn.comm_half_angle, sn.link_occulting_radius)
        self._j_in_view = getattr(world.policy, "j_scope", "domain") == "field-of-regard"
        self.tracker = None  # search and track (ssa.sim.tracking): only when it changes anything
        if world.tracking is not None and world.tracking.active:
            from ssa.sim.tracking import Tracker

            self.tracker = Tracker(world)

    # -- pieces of a step -------------------------------------------------------------

    def fields_of_regard(self, sensor_fixed: np.ndarray) -> np.ndarray:
        """(S, N) bool: which cell centroids each sensor can see."""
        return self._fov(sensor_fixed)

    def J(self) -> np.ndarray:
        """Uncertainty cost (5.17) per sensor (S,), cells counted (docs/decision.md: J counts cells)."""
        return self.H.sum(axis=1) / self.H_max_total

    def policy_J(self, fov: np.ndarray) -> np.ndarray:
        """The J (S,) in the policy's c_obs = gamma * J: :meth:`J` over the whole domain, or,
        with ``j_scope = "field-of-regard"``, over the cells in each sensor's field of regard
        ``fov`` (S, N) (0 for a sensor that sees none)."""
        if not self._j_in_view:
            return self.J()
        n = fov.sum(axis=1)
        seen = np.where(fov, self.H, 0.0).sum(axis=1)
        return np.where(n > 0, seen / (np.log(self.K) * np.maximum(n, 1)), 0.0)

    def _policy_rows(self, rows: np.ndarray, J: np.ndarray) -> tuple:
        """``policy.evaluate`` on flat rows ``rows`` (R,) = sensor * N + cell of the maps, with
        c_obs from J (S,) of each row's sensor; one call per likelihood group (one for the
        built-in scenarios). Returns (observe, decided, decision) (R,) each, aligned with rows."""
        w = self.world
        sensor = rows // self.N
        if len(self._lik_groups) == 1:
            if not len(rows):
                return np.empty(0, bool), np.empty(0, bool), np.empty(0, np.int64)
            return w.policy.evaluate(self.logp[rows], w.sensors.likelihood[0], self.n_obs.reshape(-1)[rows], J[sensor])
        out = (np.empty(len(rows), bool), np.empty(len(rows), bool), np.empty(len(rows), np.int64))
        gid = self._group_of[sensor]
        for g, group in enumerate(self._lik_groups):
            sel = np.flatnonzero(gid == g)
            if len(sel):
                r = rows[sel]
                res = w.policy.evaluate(self.logp[r], w.sensors.likelihood[group[0]], self.n_obs.reshape(-1)[r],
                                        J[sensor[sel]])
                for o, v in zip(out, res):
                    o[sel] = v
        return out

    def propagate(self, t: float) -> Kinematics:
        """Stage 1-2: inertial states at t [s] of objects (No, 2) and sensors (S, 2) [km, km/s],
        the Earth angle theta_E(t) [rad] and the Earth-fixed positions [km]."""
        w = self.world
        theta = w.theta0 + OMEGA_EARTH * t
        r_o, v_o = w.object_states(t)
        r_s, v_s = w.sensors.positions(t, w.theta0)
        return Kinematics(t, theta, r_o, v_o, r_s, v_s, inertial_to_fixed(r_o, theta), inertial_to_fixed(r_s, theta))

    def cells_and_truth(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray, int]:
        """Stage 3: (cell of every object (No,) int64, -1 outside; true state of every cell
        (N,) int8; number of shared cells), see :func:`truth_of_cells`."""
        w = self.world
        obj_cells = w.grid.cell_of(kin.object_fixed) if len(kin.object_r) else np.empty(0, dtype=np.int64)
        truth, shared = truth_of_cells(obj_cells, w.object_ids, w.object_labels, self.N)
        return obj_cells, truth, shared

    def predict(self) -> bool:
        """Stage 3b: with a non-identity transition model, after the first step, move every
        belief map forward in place; returns whether it did."""
        model = self.world.transition_model
        if model is None or self.k == 0:
            return False
        model.predict(self.logp)
        self.H = entropy(self.logp).reshape(self.S, self.N)
        return True

    def move_tracks(self, kin: Kinematics) -> np.ndarray | None:
        """Stage 3c (search and track only): drop lost tracks, predict the others, move the
        occupancy of confirmed tracks that changed cell (``ssa.sim.tracking``); returns the
        changed flat rows (U,), or None without tracking."""
        if self.tracker is None:
            return None
        moved = self.tracker.predict(kin, self.logp, self.k)
        held = self.tracker.hold(self.logp, kin)
        if len(held):
            moved = np.union1d(moved, held)
        if len(moved):
            self.H.reshape(-1)[moved] = entropy(self.logp[moved])
            self.verdict_valid.reshape(-1)[moved] = False
        return moved

    def choose(self, fov: np.ndarray, J: np.ndarray, predicted: bool) -> tuple[list, list]:
        """Stage 5: per sensor, its field-of-regard cells (F_s,) and which of them it observes
        (F_s,) bool, from the policy on its own belief with c_obs = gamma * J (J (S,))."""
        rows = np.flatnonzero(fov)
        # a cell reviewed at the end of the last step (same belief, same J) keeps that verdict
        todo = rows if predicted else rows[~self.verdict_valid.reshape(-1)[rows]]
        if len(todo):
            self.observe_verdict.reshape(-1)[todo] = self._policy_rows(todo, J)[0]
        want = self.observe_verdict.reshape(-1)[rows]
        b = np.searchsorted(rows, np.arange(self.S + 1) * self.N)  # each sensor's span of the sorted rows
        return ([rows[b[s]:b[s + 1]] - s * self.N for s in range(self.S)],
                [want[b[s]:b[s + 1]] for s in range(self.S)])

    def observe(self, fov_cells: list, want: list, truth: np.ndarray) -> tuple[list, list, np.ndarray]:
        """Stage 6: per sensor, the cells observed (M_s,) and the sampled values (M_s,) int8,
        each sensor with its own generator; and the counts (S,) int64."""
        obs_cells, obs_values = [], []
        for s in range(self.S):
            cells = fov_cells[s][want[s]] if len(fov_cells[s]) else fov_cells[s]
            values = self.samplers[s].draw(truth[cells], self.rngs[s]) if len(cells) \
                else np.empty(0, dtype=np.int8)
            obs_cells.append(cells)
            obs_values.append(values)
        n_obs_step = np.array([len(c) for c in obs_cells], dtype=np.int64)
        self.n_obs_total += n_obs_step
        return obs_cells, obs_values, n_obs_step

    def links(self, sensor_fixed: np.ndarray) -> np.ndarray:
        """Stage 7: the symmetric link graph (S, S) bool; the diagonal says each sensor hears itself."""
        if self.S == 1:
            return np.ones((1, 1), bool)
        return links_from_reach(self._reach(sensor_fixed, sensor_fixed))

    def fuse(self, obs_cells: list, obs_values: list, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stage 8: every observation into its taker's and the taker's neighbours' maps
        (:func:`ssa.core.fusion.fuse_step`); returns (touched (U,) flat rows, fused per sensor (S,))."""
        touched, counts = fuse_step(self.logp, obs_cells, obs_values, links, self.log_likelihood)
        if not counts.any():
            return touched, np.zeros(self.S, dtype=np.int64)
        self.n_obs += counts
        self.H.reshape(-1)[touched] = entropy(self.logp[touched])
        return touched, counts.sum(axis=1)

    def decide(self, touched: np.ndarray, fov: np.ndarray, predicted: bool) -> tuple[np.ndarray, np.ndarray]:
        """Stage 9: re-evaluate decisions where a sensor looked (its field of regard) or its
        belief changed; returns (J after the update (S,), the changed flat rows (U,))."""
        S, N = self.S, self.N
        J_after = self.J()
        J_policy = self.policy_J(fov)
        changed = np.zeros((S, N), dtype=bool)
        changed.reshape(-1)[touched] = True
        if predicted:  # every cell's belief moved: all deltas recorded, all decisions reviewed
            touched = np.arange(S * N)
            changed[:] = True
        review = np.flatnonzero(changed | fov)
        observe, dec, choice = self._policy_rows(review, J_policy)
        # a verdict stays valid for the next step while its inputs (belief, J) do not move
        self.verdict_valid[:] = False
        if not self._j_in_view:
            self.verdict_valid.reshape(-1)[review] = True
        self.observe_verdict.reshape(-1)[review] = observe
        self.decided.reshape(-1)[review] = dec
        self.decision.reshape(-1)[review] = choice
        return J_after, touched

    def step(self, want_record: bool = False, want_beliefs: bool = False) -> StepRecord:
        """Advance one step through the stages, in the order of the module doc.

        Returns the step's :class:`StepRecord`; its per-sensor part (``sensors``, ``links``)
        is built only with ``want_record`` and the full maps (``beliefs``) only with
        ``want_beliefs``; ``metrics`` is always there.
        """
        w = self.world
        t = self.k * w.step_s
        kin = self.propagate(t)
        obj_cells, truth, shared = self.cells_and_truth(kin)
        predicted = self.predict()
        moved = self.move_tracks(kin)
        fov = self.fields_of_regard(kin.sensor_fixed)
        J_before = self.policy_J(fov)
        fov_cells, want = self.choose(fov, J_before, predicted)
        if self.tracker is not None:
            want, track_looks = self.tracker.allocate(fov_cells, want, J_before, self.logp, kin, self.k)
        obs_cells, obs_values, n_obs_step = self.observe(fov_cells, want, truth)
        if self.tracker is not None:
            measurements = self.tracker.measure(obs_cells, track_looks, obj_cells, kin)
        links = self.links(kin.sensor_fixed)
        try:
            touched, n_fused = self.fuse(obs_cells, obs_values, links)
        except ImpossibleObservation as exc:
            raise impossible_observation(exc.rows, self.k, t, self.N, self.world.sensors) from None
        if moved is not None and len(moved):
            touched = np.union1d(touched, moved)
        if self.tracker is not None:  # what the observations said at tracked cells, bounded by the tracks
            held = self.tracker.hold(self.logp, kin, only=touched)
            if len(held):
                self.H.reshape(-1)[held] = entropy(self.logp[held])
                touched = np.union1d(touched, held)
        J_after, touched = self.decide(touched, fov, predicted)
        tracking = None
        if self.tracker is not None:
            tracking = self.tracker.update(measurements, links, self.decided, self.decision, kin, t)
        missed, false, miscls = error_counts(self.decided, self.decision, truth)
        metrics = StepMetrics(
            J=J_after, c_obs=_policy_c_obs(w.policy, J_before), n_obs_step=n_obs_step,
            n_obs_total=self.n_obs_total.copy(), n_fused_step=n_fused, n_decided=self.decided.sum(axis=1),
            missed=missed, false=false, misclassified=miscls, shared_cells=shared,
        )
        self.times = advance_first_times(self.times, t, obj_cells, w.object_labels, fov, self.decided, self.decision)
        self.last_object_cells = obj_cells
        self.k += 1
        sensors, pairs = (self._sensor_steps(fov_cells, obs_cells, obs_values, touched), self._linked_pairs(links)) \
            if want_record else (None, None)
        return StepRecord(
            step=self.k - 1, t_s=t, earth_angle_rad=float(kin.theta),
            object_ids=w.object_ids, object_labels=w.object_labels, object_r=kin.object_r, object_v=kin.object_v,
            object_cells=obj_cells, sensor_ids=w.sensors.ids, sensor_r=kin.sensor_r, sensor_v=kin.sensor_v,
            sensors=sensors, links=pairs, metrics=metrics,
            beliefs=probabilities(self.logp).reshape(self.S, self.N, self.K) if want_beliefs else None,
            tracking=tracking,
        )

    def _sensor_steps(self, fov_cells: list, obs_cells: list, obs_values: list, touched: np.ndarray) -> list:
        """Stage 11: the per-sensor part of the record (changed cells as deltas, decided cells).

        ``touched`` (sorted flat rows) and the decided rows are split by sensor once, in the
        recording's dtypes (int32 cells, uint8 decisions); each sensor's arrays are views.
        """
        N, K = self.N, self.K
        starts = self._row_starts
        bounds = np.searchsorted(touched, starts).tolist()
        probs_touched = probabilities(self.logp[touched]) if len(touched) else np.empty((0, K))
        changed_local = (touched % N).astype(np.int32)  # the recording's dtypes, converted once
        dec_flat = np.flatnonzero(self.decided)  # sorted: sensor-major
        dec_bounds = np.searchsorted(dec_flat, starts).tolist()
        dec_all = self.decision.reshape(-1)[dec_flat].astype(np.uint8)
        dec_local = (dec_flat % N).astype(np.int32)
        return [SensorStep(field_of_regard=fov, observed=obs, values=val,
                           changed_cells=changed_local[lo:hi], changed_probs=probs_touched[lo:hi],
                           decided_cells=dec_local[dlo:dhi], decisions=dec_all[dlo:dhi])
                for fov, obs, val, lo, hi, dlo, dhi in zip(fov_cells, obs_cells, obs_values, bounds, bounds[1:],
                                                            dec_bounds, dec_bounds[1:])]

    def _linked_pairs(self, links: np.ndarray) -> np.ndarray:
        """(P, 2) int32 linked pairs of sensor ids, first < second, in row-major order."""
        return self._pair_ids[links[self._pair_rows, self._pair_cols]]

    def outcomes(self) -> list[ObjectOutcome]:
        """Per object: first view and first correct decision so far (``ssa.core.outcomes``)."""
        w = self.world
        return outcome_records(w.object_ids, w.object_labels, self.times, w.sensors.ids)


def simulate(world: World, *, record=None, progress: bool = False,
             should_stop: Callable[[], bool] | None = None) -> SimulationResult:
    """Run ``world`` for its n_steps; return per-step metrics (T, S) and per-object outcomes.

    ``record``: an open :class:`ssa.io.writer.Recorder` (or None); each step is written
    to it, with full belief maps on its keyframe steps. The caller closes it.
    ``progress``: show a tqdm bar on stderr (appears after one second).
    ``should_stop``: polled once per step; when it returns True the run stops cleanly
    after the current step and the result says ``interrupted``.
    """
    sim = Simulation(world)
    T, S = world.n_steps, len(world.sensors)
    store = {name: np.zeros((T, S), dtype=np.float64 if name in FLOAT_METRICS else np.int64)
             for name in METRIC_NAMES}
    shared = np.zeros(T, dtype=np.int64)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=T, unit="step", delay=1.0, leave=False, dynamic_ncols=True)
    totals = None
    if sim.tracker is not None:
        from ssa.sim.tracking_totals import TrackingTotals

        totals = TrackingTotals(T, S, world.object_ids)
    t0 = time.perf_counter()
    interrupted = False
    k = 0
    try:
        for k in range(T):
            rec = sim.step(want_record=record is not None,
                           want_beliefs=record is not None and record.keyframe_due(k))
            if record is not None:
                record.write_step(rec)
            m = rec.metrics
            for name in METRIC_NAMES:
                store[name][k] = getattr(m, name)
            shared[k] = m.shared_cells
            if totals is not None:
                totals.add(k, rec.t_s, rec.tracking)
            if bar is not None:
                bar.update(1)
            if should_stop is not None and should_stop():
                interrupted = k + 1 < T
                k += 1
                break
        else:
            k = T
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    return SimulationResult(
        t_s=world.times()[:k], sensor_ids=world.sensors.ids.copy(),
        metrics={name: arr[:k] for name, arr in store.items()}, shared_cells=shared[:k],
        outcomes=sim.outcomes(), interrupted=interrupted, wall_time_s=wall,
        final_probabilities=probabilities(sim.logp).reshape(S, sim.N, sim.K),
        final_decided=sim.decided.copy(), final_decision=sim.decision.copy(),
        final_n_obs=sim.n_obs, final_object_cells=sim.last_object_cells.copy(),
        first_correct_by_sensor=sim.times.first_correct_by.copy(),
        extra={"tracking": totals.as_dict()} if totals is not None else {},
    )
