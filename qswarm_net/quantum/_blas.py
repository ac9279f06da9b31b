"""How many threads numpy's BLAS may use in this process.

A process that hosts a swarm runs its math on small matrices (the coordinator's round is
an (N, d) by (d, N) product and a few (d, d) ones, well under a millisecond at 10 000
robots), on one event loop. OpenBLAS, numpy's usual BLAS, still hands such a product to a
worker thread, which then spins for a while waiting for more: at 1 000 robots that spin was
a third of the process's CPU time (about 90 ms a round), and on a shared machine it takes a
core away from the loop. `limit_blas_threads` sets the BLAS thread count at run time, as
`OPENBLAS_NUM_THREADS` would at start-up, through threadpoolctl (which knows OpenBLAS,
MKL and BLIS, on every platform).
"""

from __future__ import annotations

__all__ = ["blas_threads", "limit_blas_threads"]


def blas_threads() -> list[int]:
    """The thread counts of the BLAS libraries numpy has loaded (empty: none found)."""
    import numpy  # noqa: F401  (loads numpy's BLAS if nothing has yet)
    from threadpoolctl import threadpool_info

    return [int(i["num_threads"]) for i in threadpool_info() if i.get("user_api") == "blas"]


def limit_blas_threads(threads: int = 1) -> bool:
    """Let numpy's BLAS use at most `threads` threads from now on, in this process.

    Returns False, changing nothing, where no BLAS library is found. Results do not
    change: a product is split among threads by blocks of its output, each computed the
    same way.
    """
    from threadpoolctl import threadpool_limits

    if not blas_threads():
        return False
    threadpool_limits(limits=int(threads), user_api="blas")
    return True
