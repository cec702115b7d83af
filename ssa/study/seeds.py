"""Per-run seeds derived from one master seed."""

from __future__ import annotations

import numpy as np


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
