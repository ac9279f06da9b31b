"""A swarm process limits numpy's BLAS to one thread at run time."""

from __future__ import annotations

from qswarm_net.quantum import limit_blas_threads
from qswarm_net.quantum._blas import blas_threads


def test_the_thread_count_of_numpys_blas_is_set_at_run_time():
    before = blas_threads()
    if not before:
        assert limit_blas_threads(1) is False  # no BLAS found: nothing to change
        return
    try:
        assert limit_blas_threads(1) is True
        assert blas_threads() == [1] * len(before)
        assert limit_blas_threads(max(before)) is True
        assert max(blas_threads()) == max(before)
    finally:
        limit_blas_threads(max(before))
