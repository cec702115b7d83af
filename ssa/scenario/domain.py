"""``[domain]`` and ``[prior]``: the polar grid and the initial belief of its cells."""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from orbits.constants import R_EARTH
from ssa.scenario._problems import problem
from ssa.scenario.fields import Deg, Km, Probabilities3, ScenarioModel
from ssa.scenario.limits import MAX_CELLS

#: altitude of the seed's domain top (5.4.4) [km]
SEED_DOMAIN_ALTITUDE_KM = 43629.0
#: default domain radii [km]: the Earth's surface to 43,629 km altitude (5.4.4)
DEFAULT_R_MIN_KM = R_EARTH
DEFAULT_R_MAX_KM = R_EARTH + SEED_DOMAIN_ALTITUDE_KM
#: seed prior (5.3.5.1): P(empty), P(F), P(G)
SEED_PRIOR = (0.7, 0.1, 0.2)


class Domain(ScenarioModel):
    """The polar grid: rings from r_min to r_max (or explicit edges) times equal sectors."""

    n_rings: int | None = Field(None, ge=1)
    ring_edges_km: list[Km] | None = None
    n_sectors: int = Field(ge=1)
    r_min_km: Km | None = Field(None, ge=0.0)
    r_max_km: Km | None = Field(None, gt=0.0)
    theta_start_deg: Deg = 0.0

    @model_validator(mode="after")
    def _grid(self) -> "Domain":
        if self.ring_edges_km is not None:
            if self.n_rings is not None:
                raise problem("ring_edges_km", "give either n_rings (uniform rings) or ring_edges_km, not both")
            for key in ("r_min_km", "r_max_km"):
                if getattr(self, key) is not None:
                    raise problem(key, "cannot be combined with ring_edges_km (the edges give the radii)",
                                  getattr(self, key))
            edges = self.ring_edges_km
            if len(edges) < 2:
                raise problem("ring_edges_km", "expected at least 2 edges (one ring)", edges)
            if edges[0] < 0.0:
                raise problem(("ring_edges_km", 0), "expected a radius >= 0", edges[0])
            bad = [i for i in range(1, len(edges)) if not edges[i] > edges[i - 1]]
            if bad:
                i = bad[0]
                raise problem(("ring_edges_km", i), f"expected strictly increasing edges, but {edges[i]!r} "
                              f"follows {edges[i - 1]!r}", edges[i])
        else:
            if self.n_rings is None:
                raise problem("n_rings", "missing: give n_rings (uniform rings) or ring_edges_km")
            if not self.r_max > self.r_min:
                raise problem("r_max_km", f"expected r_max_km > r_min_km = {self.r_min:.12g}", self.r_max)
        if self.ring_count * self.n_sectors > MAX_CELLS:  # named at the larger factor, the likelier typo
            rings = "ring_edges_km" if self.ring_edges_km is not None else "n_rings"
            key, value = (("n_sectors", self.n_sectors) if self.n_sectors >= self.ring_count
                          else (rings, self.n_rings if self.ring_edges_km is None else f"{self.ring_count} rings"))
            raise problem(key, f"{self.ring_count} rings x {self.n_sectors} sectors = "
                          f"{self.ring_count * self.n_sectors} cells, more than the limit {MAX_CELLS}", value)
        return self

    @property
    def r_min(self) -> float:
        """Inner radius of the grid [km]."""
        if self.ring_edges_km is not None:
            return self.ring_edges_km[0]
        return DEFAULT_R_MIN_KM if self.r_min_km is None else self.r_min_km

    @property
    def r_max(self) -> float:
        """Outer radius of the grid [km]."""
        if self.ring_edges_km is not None:
            return self.ring_edges_km[-1]
        return DEFAULT_R_MAX_KM if self.r_max_km is None else self.r_max_km

    @property
    def ring_count(self) -> int:
        return len(self.ring_edges_km) - 1 if self.ring_edges_km is not None else self.n_rings

    @property
    def edges(self) -> np.ndarray:
        """Ring edges (n_rings + 1,) [km], strictly increasing."""
        if self.ring_edges_km is not None:
            return np.asarray(self.ring_edges_km, dtype=float)
        return np.linspace(self.r_min, self.r_max, self.n_rings + 1)

    @property
    def n_cells(self) -> int:
        return self.ring_count * self.n_sectors

    @property
    def theta_start(self) -> float:
        """Fixed-frame angle where sector 0 starts [rad]."""
        return math.radians(self.theta_start_deg)


class PriorOverride(ScenarioModel):
    """Per-cell prior for a list of cells (``cell = ring * n_sectors + sector``)."""

    cells: list[Annotated[int, Field(ge=0)]] = Field(min_length=1)
    probabilities: Probabilities3


class Prior(ScenarioModel):
    """Initial P(empty), P(F), P(G) of every cell, with optional per-cell overrides
    (the ``(n_cells, 3)`` array: ``ssa.sim.factories.prior_array``)."""

    probabilities: Probabilities3 = list(SEED_PRIOR)
    override: list[PriorOverride] = []
