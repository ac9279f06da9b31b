"""A swarm process limits numpy's OpenBLAS to one thread at run time."""

from __future__ import annotations

import ctypes
import sys

import pytest

from qswarm_net.quantum import limit_blas_threads
from qswarm_net.quantum._blas import _loaded_openblas


def _getter():
    for path in _loaded_openblas():
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
                     "openblas_get_num_threads64_", "openblas_get_num_threads"):
            getter = getattr(lib, name, None)
            if getter is not None:
                return getter
    return None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_the_thread_count_of_numpys_openblas_is_set_at_run_time():
    get = _getter()
    if get is None:
        assert limit_blas_threads(1) is False  # another BLAS: nothing to change
        return
    before = get()
    try:
        assert limit_blas_threads(1) is True
        assert get() == 1
        assert limit_blas_threads(before) is True
        assert get() == before
    finally:
        limit_blas_threads(before)
