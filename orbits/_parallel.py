"""Launching numba prange kernels: one thread for small inputs."""

from __future__ import annotations

import numba

PARALLEL_MIN = 8192
"""Below this many work elements a kernel runs on the calling thread alone."""


def run_kernel(kernel, n_work: int, *args) -> None:
    """Call a prange kernel, on the calling thread alone when ``n_work`` is small.

    Launching the thread pool costs tens of microseconds, and milliseconds when another
    process holds the other core; below ``PARALLEL_MIN`` one thread is faster.
    """
    prev = numba.get_num_threads()
    if n_work >= PARALLEL_MIN or prev == 1:  # already one thread (a study worker): no switch
        kernel(*args)
        return
    numba.set_num_threads(1)
    try:
        kernel(*args)
    finally:
        numba.set_num_threads(prev)
