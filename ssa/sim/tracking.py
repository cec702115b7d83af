"""The search-and-track stages of a step (docs/tracking.md), called by ``ssa.sim.loop``
only when the world's ``tracking`` is active (tracking on, or a finite look budget).

Per step, in the loop's order:

- :meth:`Tracker.predict` (after the belief prediction): tracks lost at the last step
  are dropped and the cells their occupancy held fall back to the prior (the cell is
  reopened, Figure 6.5's dashed arrows); the others are predicted to t (UKF, Keplerian
  dynamics); a track that changed cell carries its cell's belief into the new cell and
  leaves the prior behind; a confirmed track whose P(position error > epsilon) exceeds
  ``lost_probability`` is lost (epsilon: ``epsilon_km``, or by default half the smaller
  side of the track's predicted cell: beyond it the track no longer knows its cell).
- :meth:`Tracker.hold` (after the moves; again before the decisions): a confirmed track
  bounds its cell's P(empty) by P(its object is outside the cell) (``track_evidence``).
- :meth:`Tracker.allocate` (after the policy's choice): the candidates are the cells the
  policy wants to look at and the tracks in view whose next measurement lowers their
  estimation risk (r1 < r0, seed 6.3.3); within each sensor's budget the largest risk
  reductions are taken (or candidates in turn, ``round-robin``).
- :meth:`Tracker.measure` (after the ternary observations): every look measures the
  objects it sees inside its cell.
- :meth:`Tracker.update` (after the decisions): measurements go to the taker and its
  linked neighbours; each receiver associates them with its tracks (chi-square gate,
  GNN), updates them, counts misses, starts tentative tracks from its own unassociated
  measurements in cells it has decided hold an object, confirms tracks.

All arrays are over tracks, measurements or looks; the only loops run over sensors.
"""

from __future__ import annotations

import numpy as np

from orbits.earth import inertial_to_fixed, fixed_to_inertial
from ssa.core.belief import log_belief, probabilities
from ssa.core.seeds import measurement_rng
from ssa.track.allocation import allocate
from ssa.track.association import candidate_pairs, gate_threshold, gnn, mahalanobis2
from ssa.track.consistency import track_errors
from ssa.track.iod import initial_state
from ssa.track.looks import innovation_renyi_gain, objects_in_looks, visible
from ssa.track.measurement import measurement_positions, sample_measurements
from ssa.track.occupancy import bound_empty, inner_distance, outside_cell_bound, search_region
from ssa.track.records import SEARCH_LOOK, TRACK_LOOK, Measurements, TrackingStep
from ssa.track.tracks import CONFIRMED, LOST, TENTATIVE, TrackTable, confirm, escaped
from ssa.track.ukf import UKFParams, innovation, predict_measurement, ukf_predict, ukf_update
from ssa.track.values import (categorical_renyi_gain, miss_above, miss_bounds, orbit_horizon, post_covariance,
                              scaled_covariance, ternary_look_value, track_look_value)


class Tracker:
    """The track table of a run and the stages that change it; see the module doc."""

    def __init__(self, world):
        self.world = world
        self.p = p = world.tracking
        s = world.sensors
        self.S, self.N = len(s), world.grid.n_cells
        self.tracks = TrackTable.empty()
        self.next_id = 1
        self.ukf = UKFParams(q=p.process_noise)
        self.rng = measurement_rng(world.seed)
        self.prior_logp = log_belief(np.asarray(world.prior, dtype=np.float64))
        self.sr = np.asarray(p.sigma_range, dtype=np.float64)
        self.sb = np.asarray(p.sigma_bearing, dtype=np.float64)
        self.budget = np.asarray(p.budget, dtype=np.int64)
        g = world.grid
        self.cell_depth = np.asarray(g.r_outer - g.r_inner)
        # the tolerance of a track's position: epsilon_km, or half its cell's smaller side
        width = 0.5 * (g.r_inner + g.r_outer) * np.asarray(g.theta_end - g.theta_start)
        self.cell_eps = 0.5 * np.minimum(self.cell_depth, width) if p.epsilon_km is None \
            else np.full(self.N, float(p.epsilon_km))
        self.outside_eps = float(self.cell_eps.max())
        self.r_max = float(np.max(g.r_outer))  # [km] the domain's outer radius
        # range sigma of an angles-only start: the bearing crosses its cell radially (depth)
        # or along the arc (width); half the longer side keeps the object within 2 sigma
        self.cell_reach = 0.5 * np.maximum(self.cell_depth, width)
        self.gate = {d: float(gate_threshold(p.gate_probability, d)) for d in (1, 2)}
        cost = getattr(world.policy, "cost", None)
        self.cost = np.asarray(cost, dtype=np.float64) if cost is not None else 1.0 - np.eye(world.n_states)
        self.gamma = float(getattr(world.policy, "gamma", 0.0) or 0.0)
        order = np.argsort(world.object_ids, kind="stable")
        self._obj_order, self._obj_sorted = order, np.asarray(world.object_ids)[order]
        self.filled = np.empty(0, np.int64)  # flat rows a track's belief was moved into this step
        self._mask = np.zeros(self.S * self.N, dtype=bool)  # scratch of _member
        self._bounds = (np.empty(0, np.int64), np.empty(0))  # this step's (rows, bounds) of hold

    def _eps(self, cells: np.ndarray) -> np.ndarray:
        """Position tolerance [km] (T,) of tracks predicted in ``cells`` (-1: outside the domain)."""
        return np.where(cells >= 0, self.cell_eps[np.maximum(cells, 0)], self.outside_eps)

    def _knows_cell(self, P: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """(T,) bool: the position of tracks with covariances ``P`` (T, 4, 4) predicted in
        ``cells`` is known to within its tolerance: P(error > epsilon) <= ``lost_probability``."""
        return ~miss_above(scaled_covariance(P, self._eps(cells)), 1.0, self.p.lost_probability)

    # -- stage 3c ---------------------------------------------------------------------

    def predict(self, kin, logp: np.ndarray, k: int) -> np.ndarray:
        """Drop last step's lost tracks, predict the rest to t, move the tracks' occupancy in
        the belief maps ``logp`` (S*N, K) in place; returns the changed flat rows.

        A track starts in a cell its sensor has decided holds an object, from a measurement
        of an object in it, so that cell's "occupied" is the track's object's: the track
        *holds* it (tentative tracks too: left behind, it would be a false detection). A
        holding track that changes cell carries the belief into the new cell and leaves the
        prior behind; one leaving the domain takes the belief along and holds no cell until
        it is back inside with its position known to within its tolerance (P(error >
        epsilon) <= ``lost_probability``), when it puts the belief into its predicted cell.
        ``self.filled`` keeps the rows this step's moves wrote a track's belief into.
        """
        t, N = self.tracks, self.N
        vac_candidates = [np.empty(0, np.int64)]
        reopen = np.empty(0, np.int64)
        if len(t):
            lost = t.status == LOST
            held = lost & (t.cell >= 0) & t.holds
            vac_candidates.append(t.sensor[held] * N + t.cell[held])
            if held.any() and k > 0:  # a track that knew its cell reopens where its object may be
                reopen = search_region(t.x[held], t.P[held], t.sensor[held], self.world.grid, N, kin.theta,
                                       self.world.step_s, self.ukf)
            t = t.select(~lost)
        src = dst = dep = np.empty(0, np.int64)
        dep_logp = np.empty((0, logp.shape[1]))
        if len(t) and k > 0:
            # a track whose estimate has escaped (ssa.track.tracks.escaped) is lost where it is,
            # unpredicted: a tentative track out of every sensor's view counts no misses, and one
            # had drifted to 1e19 km until its covariance broke the filter
            esc = escaped(t.x, t.P, self.r_max, self.ukf.mu)
            if not esc.any():  # the usual case: every track is predicted, no copies
                x, P, cell, known = self._predicted(t, slice(None), k, kin)
            else:
                go = np.flatnonzero(~esc)
                x, P, cell = t.x.copy(), t.P.copy(), t.cell.copy()
                known = np.zeros(len(t), dtype=bool)
                if len(go):
                    x[go], P[go], cell[go], known[go] = self._predicted(t, go, k, kin)
            newly_lost = ((t.status == CONFIRMED) & ~known) | esc
            moved = ~newly_lost & (cell != t.cell) & (t.cell >= 0) & t.holds
            carried = moved & (cell >= 0)
            taken = moved & ~carried  # leaves the domain: no cell to carry the belief into
            src = t.sensor[carried] * N + t.cell[carried]
            dst = t.sensor[carried] * N + cell[carried]
            t.belief[taken] = logp[t.sensor[taken] * N + t.cell[taken]]
            deposit = ~newly_lost & ~t.holds & known & (cell >= 0)
            dep = t.sensor[deposit] * N + cell[deposit]
            dep_logp = t.belief[deposit]
            vac_candidates.append(t.sensor[moved] * N + t.cell[moved])
            t.holds = (t.holds & ~taken) | deposit
            t.x, t.P = x, P
            t.cell = np.where(newly_lost, t.cell, cell)
            t.status = np.where(newly_lost, LOST, t.status).astype(np.uint8)
        self.tracks = t
        live = (t.status != LOST) & (t.cell >= 0) & t.holds
        occupied = t.sensor[live] * N + t.cell[live]
        filled = np.concatenate([dst, dep])
        vac = np.unique(np.concatenate(vac_candidates))
        vac = vac[(~self._member(vac, occupied) | self._member(vac, src)) & ~self._member(vac, filled)]
        # cells the lost objects may be in, believed empty: back to the prior, to be searched again
        if len(reopen):
            keep = (probabilities(logp[reopen])[:, 0] > 0.5) & np.any(logp[reopen] != self.prior_logp[reopen % N],
                                                                       axis=1)
            reopen = reopen[keep]
        reopen = reopen[~self._member(reopen, filled) & ~self._member(reopen, occupied)]
        vac = np.union1d(vac, reopen)
        carried_logp = logp[src].copy()
        logp[vac] = self.prior_logp[vac % N]
        logp[dst] = carried_logp
        logp[dep] = dep_logp
        self.filled = np.unique(filled)
        return np.unique(np.concatenate([vac, filled]))

    def _predicted(self, t: TrackTable, rows, k: int, kin):
        """(x, P, cell, known) of tracks ``rows`` of ``t`` predicted to step k: from their last
        update, in one unscented transform (chained 60 s steps refit a Gaussian at each step and,
        over a coast of hours, end far more confident than the truth warrants; docs/tracking.md).
        known: the position is known to within epsilon (by default half the predicted cell's
        smaller side: beyond it the track no longer knows its cell). A confirmed track that no
        longer knows it is lost; a tentative one, wide by construction, is lost by its misses
        only (or when it escapes)."""
        x, P = ukf_predict(t.x_u[rows], t.P_u[rows], k * self.world.step_s - t.t_u[rows], self.ukf)
        cell = self.world.grid.cell_of(inertial_to_fixed(x[:, :2], kin.theta))
        return x, P, cell, self._knows_cell(P, cell)

    def _member(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``np.isin(a, b)`` for flat rows in [0, S*N), through a scratch mask (no sort)."""
        m = self._mask
        m[b] = True
        out = m[a]
        m[b] = False
        return out

    def _cell_bounds(self, kin) -> tuple[np.ndarray, np.ndarray]:
        """(flat rows (R,), bounds (R,)) of the cells the confirmed tracks hold: P(the track's
        object is outside the cell) bounded from its estimate and covariance
        (``ssa.track.occupancy``); several tracks of a sensor in one cell give the tightest."""
        t, N = self.tracks, self.N
        sel = np.flatnonzero((t.status == CONFIRMED) & t.holds & (t.cell >= 0)) if self.p.track_evidence and len(t) \
            else np.empty(0, np.int64)
        if not len(sel):
            return np.empty(0, np.int64), np.empty(0)
        g, c = self.world.grid, t.cell[sel]
        xf = inertial_to_fixed(t.x[sel, :2], kin.theta)
        d = inner_distance(np.hypot(xf[:, 0], xf[:, 1]), np.arctan2(xf[:, 1], xf[:, 0]), g.r_inner[c], g.r_outer[c],
                           g.theta_start[c], g.theta_end[c], g.n_sectors)
        rows, inv = np.unique(t.sensor[sel] * N + c, return_inverse=True)
        tight = np.ones(len(rows))
        np.minimum.at(tight, inv, outside_cell_bound(d, t.P[sel][:, :2, :2]))
        return rows, tight

    def hold(self, logp: np.ndarray, kin, only: np.ndarray | None = None) -> np.ndarray:
        """Bound, in place, every sensor's P(empty) of the cells its confirmed tracks hold by
        :meth:`_cell_bounds` (nothing without ``track_evidence``); returns the changed flat
        rows. With ``only`` (flat rows): this step's bounds again, on those rows alone (the
        tracks have not changed since the first call, and a row nothing touched since is
        still within its bound)."""
        if only is None:
            self._bounds = self._cell_bounds(kin)
        rows, tight = self._bounds
        if only is not None and len(rows):
            keep = self._member(rows, only)
            rows, tight = rows[keep], tight[keep]
        if not len(rows):
            return np.empty(0, np.int64)
        new = bound_empty(logp[rows], tight)
        changed = np.any(new != logp[rows], axis=1)
        logp[rows[changed]] = new[changed]
        return rows[changed]

    # -- stage 5b ---------------------------------------------------------------------

    def _track_candidates(self, kin):
        """Tracks in view of their own sensor: (index (C,), P_post (C, 4, 4), gain (C,) bits)."""
        t, s = self.tracks, self.world.sensors
        if not self.p.enabled or not len(t):
            return np.empty(0, np.int64), np.empty((0, 4, 4)), np.empty(0)
        own = t.sensor
        ok = (t.status != LOST) & (t.cell >= 0)
        ok &= visible(kin.sensor_r[own], t.x[:, :2], s.max_range[own], s.max_half_angle[own], s.occulting_radius[own])
        idx = np.flatnonzero(ok)
        if not len(idx):
            return idx, np.empty((0, 4, 4)), np.empty(0)
        si = own[idx]
        _, S, Pxz = predict_measurement(t.x[idx], t.P[idx], kin.sensor_r[si], self.sr[si], self.sb[si], self.ukf)
        return idx, post_covariance(t.P[idx], S, Pxz), innovation_renyi_gain(S, self.sr[si], self.sb[si])

    def _look_values(self, P: np.ndarray, P_post: np.ndarray, eps: np.ndarray, c_obs: np.ndarray) -> np.ndarray:
        """r0 - r1 (C,) of one more measurement of tracks with covariance P (C, 4, 4), P_post
        after it, tolerance eps (C,) [km] and observation cost c_obs (C,): (6.14)-(6.16)
        with the uniform cost (6.13). r0 - r1 <= m(P) - kappa c_obs, so a track whose miss
        probability is negligible (upper bound below 1e-12 beyond the cost) gets -inf
        without the exact quadrature."""
        v = np.full(len(eps), -np.inf)
        _, upper = miss_bounds(scaled_covariance(P, eps), 1.0)
        w = np.flatnonzero(upper - self.p.kappa * c_obs > 1e-12)
        if len(w):
            v[w] = track_look_value(scaled_covariance(P[w], eps[w]), scaled_covariance(P_post[w], eps[w]), 1.0, c_e=(1.0, 1.0),
                                    kappa=self.p.kappa, c_obs=c_obs[w])
        return v

    def _track_scores(self, ti: np.ndarray, P_post: np.ndarray, c_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scores (C,) and which candidates to keep (C,) bool, for looks at tracks ``ti`` (C,)
        with P_post (C, 4, 4) after the look and observation costs c_obs (C,).

        The score is r0 - r1 now (seed 6.3.3), kept where positive. With ``look_horizon =
        "orbit"``, also one orbit ahead (:func:`orbit_horizon`): propagated without and with
        the look, P and P_post give the risks of an estimate that must still know its cell
        when the object comes round again (between two passes over a ground sensor a LEO
        track otherwise outgrows its cell). A look that pays only ahead scores minus its
        observation cost, below every look that pays now: it takes a look the budget has
        left over.
        """
        eps = self._eps(self.tracks.cell[ti])
        P_now, x = self.tracks.P[ti], self.tracks.x[ti]
        v = self._look_values(P_now, P_post, eps, c_obs)
        if self.p.look_horizon != "orbit":
            return v, v > 0.0
        horizon = orbit_horizon(x)
        with np.errstate(over="ignore", invalid="ignore"):  # a wide track's sigma points may escape:
            _, Q0 = ukf_predict(x, P_now, horizon, self.ukf)  # its horizon is dropped below
            _, Q1 = ukf_predict(x, P_post, horizon, self.ukf)
        ok = np.flatnonzero(np.isfinite(Q0).all(axis=(1, 2)) & np.isfinite(Q1).all(axis=(1, 2)))
        ahead = np.zeros(len(ti), dtype=bool)
        if len(ok):
            ahead[ok] = self._look_values(Q0[ok], Q1[ok], eps[ok], c_obs[ok]) > 0.0
        later = ahead & ~(v > 0.0)
        v = np.where(later, -self.p.kappa * c_obs, v)
        return v, (v > 0.0) | later  # r1 < r0, now or one orbit ahead

    def allocate(self, fov_cells: list, want: list, J: np.ndarray, logp: np.ndarray, kin, k: int):
        """Spend each sensor's budget: returns (want (per sensor, bool over its field-of-regard
        cells), track looks (L_t,) track indices)."""
        S, N = self.S, self.N
        lik = self.world.sensors.likelihood
        cells = [fov_cells[s][want[s]] for s in range(S)]
        n_cells = np.array([len(c) for c in cells], dtype=np.int64)
        rows = np.concatenate([s * N + c for s, c in enumerate(cells)]) if n_cells.sum() else np.empty(0, np.int64)
        cell_group = np.repeat(np.arange(S), n_cells)
        ti, P_post, g_track = self._track_candidates(kin)
        need_scores = bool(np.any(self.budget >= 0))
        g_cell = np.zeros(len(rows))
        v_cell = np.zeros(len(rows))
        if len(rows) and (need_scores or len(ti)):
            lp = logp[rows]
            p = probabilities(lp)
            bounds = np.concatenate([[0], np.cumsum(n_cells)])
            for s in range(S):  # each sensor has its own likelihood
                lo, hi = bounds[s], bounds[s + 1]
                if hi > lo:
                    g_cell[lo:hi] = categorical_renyi_gain(p[lo:hi], lik[s])
                    if need_scores:
                        v_cell[lo:hi] = ternary_look_value(lp[lo:hi], lik[s], self.cost,
                                                           np.full(hi - lo, self.gamma * J[s]))
        track_group = self.tracks.sensor[ti]
        v_track = np.zeros(len(ti))
        if len(ti):
            best = np.full(S, -np.inf)
            np.maximum.at(best, cell_group, g_cell)
            np.maximum.at(best, track_group, g_track)
            c_obs = best[track_group] - g_track  # (6.22): loss of gain against the sensor's best look
            v_track, keep = self._track_scores(ti, P_post, c_obs)
            ti, track_group, v_track = ti[keep], track_group[keep], v_track[keep]
        if need_scores:
            group = np.concatenate([cell_group, track_group])
            chosen = allocate(group, np.concatenate([v_cell, v_track]), self.budget, method=self.p.allocation,
                              offset=k)
            cell_chosen, track_chosen = chosen[:len(rows)], chosen[len(rows):]
            bounds = np.concatenate([[0], np.cumsum(n_cells)])
            new_want = []
            for s in range(S):
                w = np.zeros(len(fov_cells[s]), dtype=bool)
                w[np.flatnonzero(want[s])[cell_chosen[bounds[s]:bounds[s + 1]]]] = True
                new_want.append(w)
            want, ti = new_want, ti[track_chosen]
        return want, ti

    # -- stage 6b ---------------------------------------------------------------------

    def measure(self, obs_cells: list, track_looks: np.ndarray, obj_cells: np.ndarray, kin) -> Measurements:
        """Range-bearing measurements of every object seen inside a looked cell."""
        S, s = self.S, self.world.sensors
        n = np.array([len(c) for c in obs_cells], dtype=np.int64)
        look_sensor = np.concatenate([np.repeat(np.arange(S), n), self.tracks.sensor[track_looks]])
        look_cell = np.concatenate([np.concatenate(obs_cells).astype(np.int64) if n.sum() else np.empty(0, np.int64),
                                    self.tracks.cell[track_looks]])
        look_kind = np.concatenate([np.full(n.sum(), SEARCH_LOOK, np.uint8), np.full(len(track_looks), TRACK_LOOK,
                                                                                     np.uint8)])
        self._track_looks = track_looks
        self._search_looks = n
        if not self.p.enabled or not len(look_cell) or not len(obj_cells):  # a budget alone measures nothing
            return Measurements.empty()
        li, oi = objects_in_looks(look_cell, obj_cells)
        taker = look_sensor[li]
        ok = visible(kin.sensor_r[taker], kin.object_r[oi], s.max_range[taker], s.max_half_angle[taker],
                     s.occulting_radius[taker])
        li, oi, taker = li[ok], oi[ok], taker[ok]
        sensor_r = kin.sensor_r[taker]
        z = sample_measurements(kin.object_r[oi], sensor_r, self.sr[taker], self.sb[taker], self.rng)
        return Measurements(taker=taker, kind=look_kind[li], cell=look_cell[li], object_index=oi, z=z,
                            sensor_r=sensor_r)

    # -- stage 9b ---------------------------------------------------------------------

    def update(self, m: Measurements, links: np.ndarray, decided: np.ndarray, decision: np.ndarray, kin,
               t_s: float) -> TrackingStep:
        """Associate, update, count misses, start and confirm tracks; returns the step's record."""
        p, tr, N = self.p, self.tracks, self.N
        T = len(tr)
        associated = np.zeros(self.S, dtype=np.int64)
        # deliveries: measurement r -> every sensor linked to its taker (itself included)
        d_m, d_r = np.nonzero(links[m.taker]) if len(m) else (np.empty(0, np.int64), np.empty(0, np.int64))
        hit_t = hit_d = np.empty(0, np.int64)
        gated = np.zeros(len(d_m), dtype=bool)  # inside the gate of some track of its receiver
        g = self.world.grid
        mpos, spread = measurement_positions(m.z, m.sensor_r, fixed_to_inertial(g.centroids[m.cell], kin.theta),
                                             self.sr[m.taker], self.sb[m.taker], self.cell_depth[m.cell],
                                             g.r_outer[m.cell] * (g.theta_end - g.theta_start)[m.cell])
        if T and len(d_m):
            active = np.flatnonzero(tr.status != LOST)
            reach = 3.0 * np.sqrt(np.trace(tr.P[active][:, :2, :2], axis1=1, axis2=2))
            angles_d = ~np.isfinite(self.sr[m.taker[d_m]])
            pairs = []
            for kind in (False, True):  # range-bearing, then angles-only deliveries: each its own spread
                sel = np.flatnonzero(angles_d == kind)
                if len(sel):
                    ci, di = candidate_pairs(tr.x[active, :2], reach + spread[d_m[sel]].max(), tr.sensor[active],
                                             mpos[d_m[sel]], d_r[sel])
                    pairs.append((active[ci], sel[di]))
            ti = np.concatenate([a for a, _ in pairs]) if pairs else np.empty(0, np.int64)
            di = np.concatenate([b for _, b in pairs]) if pairs else np.empty(0, np.int64)
            mm = d_m[di]
            z_hat, S_, _ = predict_measurement(tr.x[ti], tr.P[ti], m.sensor_r[mm], self.sr[m.taker[mm]],
                                               self.sb[m.taker[mm]], self.ukf)
            angles = ~np.isfinite(self.sr[m.taker[mm]])
            d2 = mahalanobis2(innovation(m.z[mm], z_hat), S_, angles)
            inside = d2 <= np.where(angles, self.gate[1], self.gate[2])
            meas_miss = np.where(angles_d, self.gate[1], self.gate[2])
            hit_t, hit_d = gnn(ti[inside], di[inside], d2[inside], T, len(d_m), self.gate[2], meas_miss)
            gated[di[inside]] = True
        if len(hit_t):
            mm = d_m[hit_d]
            res = ukf_update(tr.x[hit_t], tr.P[hit_t], m.z[mm], m.sensor_r[mm], self.sr[m.taker[mm]],
                             self.sb[m.taker[mm]], self.ukf)
            tr.x[hit_t], tr.P[hit_t] = res.x, res.P
            tr.anchor(hit_t, t_s)
            tr.hits[hit_t] += 1
            tr.object_id[hit_t] = self.world.object_ids[m.object_index[mm]]
            np.add.at(associated, d_r[hit_d], 1)
        hit = np.zeros(T, dtype=bool)
        hit[hit_t] = True
        tr.misses[hit] = 0
        looked = np.zeros(T, dtype=bool)
        looked[self._track_looks] = True
        if T and len(m):  # an own search look at a track's predicted cell looks at it too
            own = np.unique(m.taker[m.kind == SEARCH_LOOK] * N + m.cell[m.kind == SEARCH_LOOK])
            looked |= np.isin(tr.sensor * N + tr.cell, own)
        missed = looked & ~hit & (tr.status != LOST)
        tr.misses[missed] += 1
        tr.status = np.where((tr.status != LOST) & (tr.misses >= p.miss_limit), LOST, tr.status).astype(np.uint8)
        ready = (tr.status == TENTATIVE) & (tr.hits >= p.confirm_hits)
        known = np.zeros(T, dtype=bool)
        if ready.any():  # confirmed only once its position is known to within its tolerance
            r = np.flatnonzero(ready)
            known[r] = self._knows_cell(tr.P[r], tr.cell[r])
        tr.status = confirm(tr.status, tr.hits, p.confirm_hits, known)
        # new tentative tracks, at each receiver, from the measurements no track took in cells the
        # receiver has decided hold an object: its own, and its neighbours' in cells where it
        # measured nothing itself (an angles-only one placed at the looked cell's range, as for
        # the taker: the cell it was decided in is the receiver's evidence too)
        used = np.zeros(len(d_m), dtype=bool)
        used[hit_d] = True
        start = np.empty(0, np.int64)
        if len(d_m):
            key = d_r * N + m.cell[d_m]
            # one taker's measurements per (receiver, cell): its own if it has any, else the
            # first neighbour's (two sensors measuring the same objects would start two tracks
            # each); none inside a gate of its tracks (a track holds that object already)
            rank = np.where(d_r == m.taker[d_m], -1, m.taker[d_m])
            first = np.full(self.S * N, np.iinfo(np.int64).max)
            np.minimum.at(first, key, rank)
            ok = ~used & ~gated & (rank == first[key])
            ok &= decided.reshape(-1)[key] & (decision.reshape(-1)[key] > 0)
            start = np.flatnonzero(ok)
        if len(start):
            mm, owner = d_m[start], d_r[start]
            guess = np.hypot(*(mpos[mm] - m.sensor_r[mm]).T)
            z0 = m.z[mm].copy()  # a noisy range can fall below 0 when its sigma is near the range itself:
            z0[:, 0] = np.maximum(z0[:, 0], 0.0)  # the track then starts at the sensor, within that sigma
            x0, P0 = initial_state(z0, m.sensor_r[mm], self.sr[m.taker[mm]], self.sb[m.taker[mm]],
                                   range_guess=guess, range_sigma_guess=self.cell_reach[m.cell[mm]],
                                   velocity_sigma_frac=p.velocity_sigma_frac)
            born = TrackTable.new(self.next_id, owner, x0, P0, self.world.object_ids[m.object_index[mm]],
                                  m.cell[mm], t_s)
            self.next_id += len(mm)
            tr = tr.append(born)
        self.tracks = tr
        return self._record(m, associated, kin)

    def _record(self, m: Measurements, associated: np.ndarray, kin) -> TrackingStep:
        tr = self.tracks
        live = (tr.object_id >= 0) & (tr.status != LOST)
        oi = self._obj_order[np.searchsorted(self._obj_sorted, tr.object_id[live])]
        sq, custody = track_errors(tr.x, tr.P, live, oi, kin.object_r)
        track_looks = np.bincount(tr.sensor[self._track_looks], minlength=self.S) if len(self._track_looks) \
            else np.zeros(self.S, np.int64)
        return TrackingStep(tracks=tr.select(np.arange(len(tr))), measurements=m, search_looks=self._search_looks,
                            track_looks=track_looks, associated=associated, custody=custody,
                            position_sq_error=sq)
