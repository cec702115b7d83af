"""The one random-seed tree of a run, and the per-run seeds of a study.

A run's ``simulation.seed`` roots ``SeedSequence(seed)``; its children are, by purpose:

- ``spawn(2)[0]``: the generator that draws the scenario's random populations (when the
  world is built);
- ``spawn(2)[1].spawn(S)``: one observation generator per sensor, in sensor order;
- ``spawn(3)[2]``: the range-bearing measurement generator of ``[tracking]``
  (``SeedSequence.spawn`` numbers children 0, 1, 2, ..., so adding it moved nothing).

A study's master seed roots its own tree: run r's ``simulation.seed`` is the first
32-bit word of child r. Nothing else in ssa-sim draws random numbers, and nothing
touches numpy's global random state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["measurement_rng", "population_rng", "observation_rngs", "run_seeds"]

_POPULATIONS, _OBSERVATIONS, _MEASUREMENTS = 0, 1, 2


def _purposes(seed: int) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(seed).spawn(3)


def population_rng(seed: int) -> np.random.Generator:
    """The generator that draws a scenario's random populations."""
    return np.random.default_rng(_purposes(seed)[_POPULATIONS])


def observation_rngs(seed: int, n_sensors: int) -> list[np.random.Generator]:
    """One observation generator per sensor (``n_sensors`` of them, in sensor order)."""
    return [np.random.default_rng(s) for s in _purposes(seed)[_OBSERVATIONS].spawn(n_sensors)]


def measurement_rng(seed: int) -> np.random.Generator:
    """The generator of the range-bearing measurement noise (all sensors, in look order)."""
    return np.random.default_rng(_purposes(seed)[_MEASUREMENTS])


def run_seeds(master_seed: int, runs: int) -> list[int]:
    """``runs`` seeds for ``simulation.seed``, one per run, from ``master_seed``.

    Run r gets ``int(SeedSequence(master_seed).spawn(runs)[r].generate_state(1)[0])``: the
    first 32-bit word of the r-th child, an int in [0, 2**32). Children are independent
    streams (numpy's spawn keys), and run r's seed does not depend on ``runs``
    (``SeedSequence.spawn`` numbers children 0, 1, ...), so adding runs keeps the old ones.
    """
    if isinstance(master_seed, bool) or not isinstance(master_seed, (int, np.integer)) or master_seed < 0:
        raise ValueError(f"master_seed must be an integer >= 0; got {master_seed!r}")
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs must be a positive integer; got {runs!r}")
    children = np.random.SeedSequence(int(master_seed)).spawn(int(runs))
    return [int(c.generate_state(1)[0]) for c in children]
