"""Latency histograms that merge across processes (percentiles do not).

The buckets are the transport's (`qswarm_net.transport.EDGES_MS`: log-spaced from 1 us to
1e6 ms, 40 per decade, a bucket spans 6 %), the ones every bus counts its latencies in: a
process sends its counts, the launcher adds them and reads percentiles off the sum.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from qswarm_net.transport import EDGES_MS, bucket_percentiles, buckets_of

__all__ = ["EDGES_MS", "dense", "histogram", "merge", "percentiles", "sparse"]


def histogram(samples_ms: Iterable[float], *, seen: int | None = None) -> list[int]:
    """Bucket counts of `samples_ms` (len(EDGES_MS) - 1 of them).

    `seen`: how many values the samples stand for (a bounded reservoir of a longer stream);
    the counts are scaled to it, so that a busy process weighs as much as it saw.
    """
    values = np.asarray(list(samples_ms), dtype=np.float64)
    counts = np.bincount(buckets_of(values), minlength=EDGES_MS.shape[0] - 1)
    if seen is not None and values.size and seen > values.size:
        counts = np.rint(counts * (seen / values.size))
    return counts.astype(np.int64).tolist()


def sparse(counts: list[int]) -> dict[str, int]:
    """{bucket index: count} of the non-empty buckets, for JSON."""
    return {str(i): int(c) for i, c in enumerate(counts) if c}


def dense(buckets: Mapping[str, int]) -> np.ndarray:
    """Counts from `sparse`; raises ValueError for an index outside the buckets."""
    out = np.zeros(EDGES_MS.shape[0] - 1, dtype=np.int64)
    for index, count in buckets.items():
        i = int(index)
        if not 0 <= i < out.shape[0]:
            raise ValueError(f"latency bucket {index!r} is outside 0..{out.shape[0] - 1}")
        out[i] += int(count)
    return out


def merge(many: Iterable[Mapping[str, Mapping[str, int]]]) -> dict[str, np.ndarray]:
    """Per family, the sum of several processes' `{family: sparse counts}`."""
    out: dict[str, np.ndarray] = {}
    for per_family in many:
        for family, buckets in per_family.items():
            counts = dense(buckets)
            if family in out:
                out[family] += counts
            else:
                out[family] = counts
    return out


def percentiles(counts: np.ndarray, qs: Iterable[float] = (50, 90, 99)) -> dict[str, float]:
    """`{"p50": ...}` in ms from bucket counts (log-interpolated inside the bucket)."""
    return bucket_percentiles(counts, qs)
