"""Launching numba prange kernels: one thread for small inputs (orbits and ssa kernels)."""

from __future__ import annotations

from contextlib import contextmanager

import numba

PARALLEL_MIN = 8192
"""Below this many work elements a kernel runs on the calling thread alone."""


@contextmanager
def one_thread():
    """numba on the calling thread alone for the block; no switch when it already runs one
    thread (a study worker), since each switch checks the thread pool."""
    prev = numba.get_num_threads()
    if prev == 1:
        yield
        return
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(prev)


@contextmanager
def threads_for(n_work: int, minimum: int = PARALLEL_MIN):
    """numba's thread pool for the block when ``n_work`` >= ``minimum`` work elements, else
    the calling thread alone (:func:`one_thread`)."""
    if n_work >= minimum:
        yield
        return
    with one_thread():
        yield


def run_kernel(kernel, n_work: int, *args, minimum: int = PARALLEL_MIN) -> None:
    """Call a prange kernel, on the calling thread alone when ``n_work`` < ``minimum``.

    Launching the thread pool costs tens of microseconds, and milliseconds when another
    process holds the other core; below ``PARALLEL_MIN`` one thread is faster.
    """
    with threads_for(n_work, minimum):
        kernel(*args)
