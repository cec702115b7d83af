"""orbits.parallel: small kernel calls run on the calling thread, and the caller's numba thread
count comes back afterwards, exceptions included."""

from __future__ import annotations

import numba
import pytest

from orbits.parallel import PARALLEL_MIN, one_thread, run_kernel, threads_for

needs_two = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread on this machine")


@needs_two
def test_one_thread_inside_and_the_count_restored_after_an_error():
    prev = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        with one_thread():
            assert numba.get_num_threads() == 1
        assert numba.get_num_threads() == 2
        with pytest.raises(RuntimeError), one_thread():
            raise RuntimeError("inside")
        assert numba.get_num_threads() == 2
        with threads_for(PARALLEL_MIN - 1):
            assert numba.get_num_threads() == 1
        with threads_for(PARALLEL_MIN):
            assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(prev)


def test_run_kernel_passes_its_arguments_and_picks_the_thread_count():
    seen = []
    prev = numba.get_num_threads()
    run_kernel(lambda a, b: seen.append((a, b, numba.get_num_threads())), 10, 1, 2)
    run_kernel(lambda a: seen.append((a, numba.get_num_threads())), 10, 3, minimum=5)
    assert seen == [(1, 2, 1), (3, prev)]
    assert numba.get_num_threads() == prev
