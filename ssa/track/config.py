"""The runtime parameters of search and track, as the loop uses them (docs/tracking.md).

Built from a scenario's ``[tracking]`` table and its sensors' ``measurement`` noise by
``ssa.sim.build``; a library user may build one directly. Units: km, s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackingParams:
    """Search-and-track settings of one run, S sensors.

    ``enabled`` False with every budget unlimited is the seed's system (the loop then
    runs exactly as without this object). ``budget`` (S,) int: looks per step per
    sensor, -1 unlimited. Noise: ``sigma_range`` (S,) [km] (inf: angles only),
    ``sigma_bearing`` (S,) [rad]. The rest as in ``ssa.scenario.tracking.Tracking``.
    """

    enabled: bool
    budget: np.ndarray  # (S,) int64, -1 unlimited
    allocation: str = "risk"  # "risk" | "round-robin"
    process_noise: float = 1e-12  # q [km^2/s^3]
    gate_probability: float = 0.999
    confirm_hits: int = 3
    miss_limit: int = 3
    epsilon_km: float | None = None  # None: half the smaller side of each track's predicted cell
    lost_probability: float = 0.5
    velocity_sigma_frac: float = 0.5
    kappa: float = 1.0
    look_horizon: str = "step"  # "step" | "orbit": when a track look is worth taking (docs/tracking.md)
    track_evidence: bool = True  # a confirmed track bounds its cell's P(empty) (docs/tracking.md)
    sigma_range: np.ndarray | None = None  # (S,) km
    sigma_bearing: np.ndarray | None = None  # (S,) rad

    @property
    def limited(self) -> bool:
        """Some sensor has a finite budget."""
        return bool(np.any(np.asarray(self.budget) >= 0))

    @property
    def active(self) -> bool:
        """Anything differs from the seed's system: tracking on or a finite budget."""
        return self.enabled or self.limited
