"""Small timing helpers shared by the benchmark modules."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable


def best_time(fn: Callable[[], object], *, repeat: int = 5, min_time: float = 0.05) -> float:
    """Best wall time of one call of ``fn`` [s], over ``repeat`` rounds.

    Each round calls ``fn`` enough times to last at least ``min_time`` seconds, so very
    fast calls are not dominated by timer resolution.
    """
    fn()  # warm-up (JIT compilation, caches)
    best = float("inf")
    for _ in range(repeat):
        n = 0
        t0 = time.perf_counter()
        while True:
            fn()
            n += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time:
                break
        best = min(best, elapsed / n)
    return best


@dataclass
class Result:
    """One benchmark figure, with the baseline measured in the same run."""

    name: str
    value: float
    unit: str
    baseline: float | None = None
    baseline_name: str = ""
    goal: str = ""
    met: bool | None = None
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """> 1: better than the baseline (a time or a size below it, a rate ("/s") above it)."""
        if self.baseline is None or self.value == 0 or self.baseline == 0:
            return None
        return self.value / self.baseline if self.unit.endswith("/s") else self.baseline / self.value
