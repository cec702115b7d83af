"""``[tracking]`` and a sensor's ``measurement``: search and track in orbit (docs/tracking.md).

With ``enabled = true`` every look at a cell also measures the objects in it (planar
range [km] and bearing [rad], Gaussian noise), a sensor that decides a cell holds an
object starts a track, tracks are filtered on Keplerian dynamics and move their
occupancy through the sensor's belief map. ``looks_per_step`` bounds the looks (search
looks at cells plus track measurements) of every sensor at every step, with tracking on
or off; unlimited (None) is the seed's behaviour.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from ssa.scenario._problems import problem
from ssa.scenario.fields import ScenarioModel
from ssa.scenario.limits import MAX_DISTANCE_KM

#: default measurement noise by sensor kind: a radar-like ground sensor (50 m, 0.5 mrad)
#: and an optical-like space sensor (angles only, 20 microrad); kept equal to ``ssa.track.measurement``
MEASUREMENT_DEFAULTS = {
    "ground": {"range_sigma_km": 0.05, "bearing_sigma_deg": math.degrees(5e-4)},
    "space": {"range_sigma_km": math.inf, "bearing_sigma_deg": math.degrees(2e-5)},
}


#: the range of noise the filter is known to handle (tests/sim/test_tracking.py runs both
#: ends): below the floors the covariances lose positive definiteness in float64 against
#: state components of 1e4 km; a range sigma above the ceiling is no range at all (inf)
RANGE_SIGMA_KM = (1e-5, 100.0)
BEARING_SIGMA_DEG = (1e-6, 10.0)


class Measurement(ScenarioModel):
    """A sensor's range-bearing noise: ``range_sigma_km`` (1e-5 .. 100 km, or ``inf`` =
    angles only) and ``bearing_sigma_deg`` (1e-6 .. 10 deg). A missing key takes the
    default of the sensor's kind."""

    range_sigma_km: float | None = Field(None, allow_inf_nan=True)  # checked below: one message for every bad value
    bearing_sigma_deg: float | None = Field(None, ge=BEARING_SIGMA_DEG[0], le=BEARING_SIGMA_DEG[1])

    @model_validator(mode="after")
    def _finite_or_inf(self) -> "Measurement":
        r, (lo, hi) = self.range_sigma_km, RANGE_SIGMA_KM
        if r is not None and not (r == math.inf or lo <= r <= hi):  # nan, -inf, <= 0 and out of range
            raise problem("range_sigma_km", f"expected a number in [{lo:g}, {hi:g}] km, or inf (angles only)", r)
        return self

    def sigmas(self, kind: str) -> tuple[float, float]:
        """(range sigma [km], bearing sigma [rad]) with the defaults of ``kind`` filled in."""
        d = MEASUREMENT_DEFAULTS[kind]
        r = self.range_sigma_km if self.range_sigma_km is not None else d["range_sigma_km"]
        b = self.bearing_sigma_deg if self.bearing_sigma_deg is not None else d["bearing_sigma_deg"]
        return float(r), math.radians(b)


class Tracking(ScenarioModel):
    """Search and track (docs/tracking.md). Every number has a documented default.

    - ``enabled``: measure, track and move track occupancy through the belief maps.
    - ``looks_per_step``: per-sensor budget of looks per step (None: unlimited, the seed).
    - ``allocation``: how a budget is spent: ``"risk"`` (the largest risk reduction per
      look, seed 6.5) or ``"round-robin"`` (candidates in turn; a baseline).
    - ``process_noise``: white-noise acceleration spectral density q [km^2/s^3].
    - ``gate_probability``: chi-square gate of the association.
    - ``confirm_hits``: associated updates before a tentative track is confirmed.
    - ``miss_limit``: consecutive looks without an associated measurement before lost.
    - ``epsilon_km``: position tolerance of the uniform estimation cost (6.13); None (the
      default): half the smaller side (radial depth, arc width) of the track's predicted
      cell, the error beyond which the track no longer knows its cell.
    - ``lost_probability``: a track whose P(position error > epsilon) exceeds it is lost.
    - ``velocity_sigma_frac``: initial velocity sigma as a fraction of the circular speed.
    - ``kappa``: weight of the observation cost in a track look's risk (6.15), (6.20).
    - ``look_horizon``: when a track look is worth taking: ``"step"`` (the default, the
      seed's rule 6.3.3: one more measurement lowers the estimation risk now) or
      ``"orbit"`` (now, or one orbital period of the track's estimate ahead; a look that
      pays only ahead takes a look the budget leaves over).
    - ``track_evidence``: a confirmed track bounds its sensor's belief that the track's
      cell is empty by the probability that its object is outside the cell (true, the
      default; false: the map hears of a track only through the occupancy it moves).
    """

    enabled: bool = False
    looks_per_step: int | None = Field(None, ge=1, le=1_000_000)
    allocation: Literal["risk", "round-robin"] = "risk"
    process_noise: float = Field(1e-12, ge=0.0, le=1.0)
    gate_probability: float = Field(0.999, gt=0.0, lt=1.0)
    confirm_hits: int = Field(3, ge=1, le=100)
    miss_limit: int = Field(3, ge=1, le=100)
    epsilon_km: float | None = Field(None, ge=1e-3, le=MAX_DISTANCE_KM)
    lost_probability: float = Field(0.5, gt=0.0, lt=1.0)
    velocity_sigma_frac: float = Field(0.5, ge=1e-3, le=2.0)
    kappa: float = Field(1.0, ge=0.0, le=1e6)
    look_horizon: Literal["step", "orbit"] = "step"
    track_evidence: bool = True

    @property
    def budget(self) -> int:
        """Looks per step per sensor; -1 for unlimited."""
        return -1 if self.looks_per_step is None else int(self.looks_per_step)
