"""Latency histograms of a fixed size: what a bus keeps of every frame's latency.

Fixed log-spaced buckets from 1 us to 1e6 ms, 40 per decade (a bucket spans 6 %). A bus
counts each frame in its family's bucket, so a run of any length costs the same few
kilobytes; histograms add up bucket by bucket (across buses, and across processes: the
`latency_histograms` of `qswarm launch`), and percentiles are read off the sum.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable

import numpy as np

__all__ = [
    "BUCKETS",
    "EDGES_MS",
    "LOW_MS",
    "LatencyHistogram",
    "bucket_of",
    "bucket_percentiles",
    "buckets_of",
]

LOW_MS = 1e-3
DECADES = 9
PER_DECADE = 40
BUCKETS = DECADES * PER_DECADE
EDGES_MS = LOW_MS * 10.0 ** (np.arange(BUCKETS + 1) / PER_DECADE)
"""Bucket i holds values in [EDGES_MS[i], EDGES_MS[i+1]); below the first edge (zero and
negative values too) counts in bucket 0, above the last in the last bucket."""

_SHIFT = -math.log10(LOW_MS) * PER_DECADE  # log10(v / LOW_MS) * PER_DECADE, as a sum


def bucket_of(value_ms: float) -> int:
    """The bucket of one latency in milliseconds."""
    if not value_ms > LOW_MS:  # nan too
        return 0
    i = int(math.log10(value_ms) * PER_DECADE + _SHIFT)
    return i if i < BUCKETS else BUCKETS - 1


def buckets_of(values_ms: np.ndarray) -> np.ndarray:
    """`bucket_of` of every value of an array (the same buckets, vectorised)."""
    values = np.asarray(values_ms, dtype=np.float64)
    out = np.zeros(values.shape, dtype=np.int64)
    above = values > LOW_MS
    out[above] = np.minimum(
        (np.log10(values[above]) * PER_DECADE + _SHIFT).astype(np.int64), BUCKETS - 1)
    return out


def bucket_percentiles(counts: np.ndarray, qs: Iterable[float] = (50, 90, 99)
                       ) -> dict[str, float]:
    """`{"p50": ...}` in ms from dense bucket counts (log-interpolated inside the bucket);
    empty when every count is zero."""
    total = int(counts.sum())
    if total == 0:
        return {}
    cumulative = np.cumsum(counts)
    out = {}
    for q in qs:
        rank = q / 100.0 * total
        i = int(np.searchsorted(cumulative, max(rank, 1e-12), side="left"))
        i = min(i, counts.shape[0] - 1)
        before = cumulative[i - 1] if i else 0
        frac = (rank - before) / counts[i] if counts[i] else 0.0
        lo, hi = np.log(EDGES_MS[i]), np.log(EDGES_MS[i + 1])
        out[f"p{q:g}"] = float(np.exp(lo + min(max(frac, 0.0), 1.0) * (hi - lo)))
    return out


class LatencyHistogram:
    """The latencies of one family in milliseconds, as counts per bucket (`EDGES_MS`).

    Its size is fixed whatever the number of values: `counts` is an array of `BUCKETS`
    machine integers (under 3 KB), allocated once. `count` is the number of values.
    """

    __slots__ = ("count", "counts")

    def __init__(self) -> None:
        self.counts = array("q", bytes(8 * BUCKETS))
        self.count = 0

    def add(self, value_ms: float) -> None:
        """Count one latency (milliseconds)."""
        self.counts[bucket_of(value_ms)] += 1
        self.count += 1

    def merge(self, other: LatencyHistogram) -> None:
        """Add another histogram's counts into this one."""
        if not other.count:
            return
        counts = self.counts
        for i, n in enumerate(other.counts):
            if n:
                counts[i] += n
        self.count += other.count

    def dense(self) -> np.ndarray:
        """Every bucket's count, `BUCKETS` of them."""
        return np.frombuffer(self.counts, dtype=np.int64).copy()

    def sparse(self) -> dict[str, int]:
        """{bucket index: count} of the non-empty buckets, for JSON."""
        return {str(i): int(n) for i, n in enumerate(self.counts) if n}

    def percentiles(self, qs: Iterable[float] = (50, 90, 99)) -> dict[str, float]:
        """`{"p50": ..., "p90": ..., "p99": ...}` in milliseconds (empty when no value)."""
        if not self.count:
            return {}
        return bucket_percentiles(self.dense(), qs)

    def __repr__(self) -> str:
        return f"LatencyHistogram(count={self.count})"
