"""How many threads numpy's BLAS may use in this process.

A process that hosts a swarm runs its math on small matrices (the coordinator's round is
an (N, d) by (d, N) product and a few (d, d) ones, well under a millisecond at 10 000
robots), on one event loop. OpenBLAS, numpy's usual BLAS, still hands such a product to a
worker thread, which then spins for a while waiting for more: at 1 000 robots that spin was
a third of the process's CPU time (about 90 ms a round), and on a shared machine it takes a
core away from the loop. `limit_blas_threads` sets OpenBLAS's thread count at run time, as
`OPENBLAS_NUM_THREADS` would at start-up.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["limit_blas_threads"]

_SETTERS = (  # OpenBLAS builds name the setter after their symbol prefix and suffix
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)


def _loaded_openblas() -> list[str]:
    """The paths of the OpenBLAS libraries this process has loaded (Linux), else []."""
    import numpy  # noqa: F401  (loads numpy's BLAS if nothing has yet)

    if not sys.platform.startswith("linux"):
        return []
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower()}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith("/"))


def limit_blas_threads(threads: int = 1) -> bool:
    """Let numpy's OpenBLAS use at most `threads` threads from now on, in this process.

    Returns False, changing nothing, where numpy's BLAS is not an OpenBLAS this finds
    (another BLAS, or not Linux). Results do not change: a product is split among threads
    by blocks of its output, each computed the same way.
    """
    done = False
    for path in _loaded_openblas():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(ctypes.c_int(int(threads)))
                done = True
                break
    return done
