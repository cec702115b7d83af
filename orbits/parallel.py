"""Launching numba prange kernels: one thread for small inputs (orbits and ssa kernels)."""

from __future__ import annotations

from contextlib import nullcontext

import numba

PARALLEL_MIN = 8192
"""Below this many work elements a kernel runs on the calling thread alone."""


class one_thread:
    """Context: numba on the calling thread alone for the block; no switch when it already
    runs one thread (a study worker), since each switch checks the thread pool. A class
    rather than a generator: it is entered around every small kernel call of a step."""

    __slots__ = ("_prev",)

    def __enter__(self):
        self._prev = numba.get_num_threads()
        if self._prev != 1:
            numba.set_num_threads(1)
        return self

    def __exit__(self, *exc) -> None:
        if self._prev != 1:
            numba.set_num_threads(self._prev)


_ALL_THREADS = nullcontext()


def threads_for(n_work: int, minimum: int = PARALLEL_MIN):
    """Context: numba's thread pool for the block when ``n_work`` >= ``minimum`` work
    elements, else the calling thread alone (:class:`one_thread`)."""
    return _ALL_THREADS if n_work >= minimum else one_thread()


def run_kernel(kernel, n_work: int, *args, minimum: int = PARALLEL_MIN) -> None:
    """Call a prange kernel, on the calling thread alone when ``n_work`` < ``minimum``.

    Launching the thread pool costs tens of microseconds, and milliseconds when another
    process holds the other core; below ``PARALLEL_MIN`` one thread is faster.
    """
    if n_work >= minimum:
        kernel(*args)
        return
    with one_thread():
        kernel(*args)
