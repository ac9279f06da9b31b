"""Counters of a link: frames, bytes, airtime, drops by cause, and delay histograms."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

__all__ = ["DROP_CAUSES", "TX_DROP_CAUSES", "DelayHistogram", "LinkStats"]

DROP_CAUSES: tuple[str, ...] = (
    "loss",
    "collision",
    "duty_cycle",
    "queue_full",
    "reassembly_timeout",
    "reassembly_evicted",
    "channel_busy",
)

TX_DROP_CAUSES: tuple[str, ...] = ("collision", "duty_cycle", "queue_full", "channel_busy")
"""The causes of frames a transmitter drops before they reach Zenoh (the others are a
receiver's): a recording of the swarm's traffic lacks exactly these frames of the link's."""

_LOW_EXP = -6          # 1 us
_HIGH_EXP = 2          # 100 s
_PER_DECADE = 20
_N_LOG_BINS = (_HIGH_EXP - _LOW_EXP) * _PER_DECADE
_LOW = 10.0**_LOW_EXP
_HIGH = 10.0**_HIGH_EXP


class DelayHistogram:
    """Delays in modelled seconds: log-spaced bins over 1 us .. 100 s (20 per decade).

    Bin 0 holds delays below 1 us (zero included), the last bin those of 100 s or more.
    `keep_samples` > 0 also keeps the first that many raw values in `samples`. The bins
    are made at the first delay: every node has two of these, and on the `ideal` link they
    stay empty (1.3 KB each saved a node).
    """

    __slots__ = ("_counts", "_keep", "count", "max", "min", "samples", "sum")

    def __init__(self, *, keep_samples: int = 0) -> None:
        self._counts: list[int] | None = None
        self.count = 0
        self.sum = 0.0
        self.min = math.inf
        self.max = -math.inf
        self._keep = keep_samples
        self.samples: list[float] = []

    @property
    def counts(self) -> list[int]:
        """The count of each bin (bin 0 below 1 us, the last 100 s or more)."""
        if self._counts is None:
            self._counts = [0] * (_N_LOG_BINS + 2)
        return self._counts

    def add(self, delay_s: float) -> None:
        """Count one delay (seconds, >= 0)."""
        if delay_s < _LOW:
            i = 0
        elif delay_s >= _HIGH:
            i = _N_LOG_BINS + 1
        else:
            i = 1 + int((math.log10(delay_s) - _LOW_EXP) * _PER_DECADE)
            if i > _N_LOG_BINS:
                i = _N_LOG_BINS
        self.counts[i] += 1
        self.count += 1
        self.sum += delay_s
        if delay_s < self.min:
            self.min = delay_s
        if delay_s > self.max:
            self.max = delay_s
        if len(self.samples) < self._keep:
            self.samples.append(delay_s)

    @property
    def mean(self) -> float:
        """Mean delay in seconds (nan when empty)."""
        return self.sum / self.count if self.count else math.nan

    @staticmethod
    def bin_edges(i: int) -> tuple[float, float]:
        """The [low, high) delay range of bin `i`, in seconds."""
        if i == 0:
            return 0.0, _LOW
        if i == _N_LOG_BINS + 1:
            return _HIGH, math.inf
        return (10.0 ** (_LOW_EXP + (i - 1) / _PER_DECADE),
                10.0 ** (_LOW_EXP + i / _PER_DECADE))

    def quantile(self, q: float) -> float:
        """Approximate q-quantile (0 <= q <= 1) from the bins, within [min, max]; nan if empty."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"q must be in [0, 1], got {q}")
        if self.count == 0:
            return math.nan
        target = q * self.count
        seen = 0
        for i, c in enumerate(self.counts):
            if c and seen + c >= target:
                lo, hi = self.bin_edges(i)
                lo = max(lo, self.min)
                hi = min(hi, self.max)
                frac = (target - seen) / c
                # geometric inside the (log-spaced) bin, linear where a log cannot be taken
                value = (lo + frac * (hi - lo) if lo <= 0.0 or hi <= lo
                         else lo * (hi / lo) ** frac)
                return min(max(value, self.min), self.max)
            seen += c
        return self.max

    def merge(self, other: DelayHistogram) -> None:
        """Add another histogram's counts into this one."""
        if other._counts is not None:
            counts = self.counts
            for i, c in enumerate(other._counts):
                counts[i] += c
        self.count += other.count
        self.sum += other.sum
        self.min = min(self.min, other.min)
        self.max = max(self.max, other.max)
        room = self._keep - len(self.samples)
        if room > 0:
            self.samples.extend(other.samples[:room])

    def as_dict(self) -> dict[str, Any]:
        """Summary for JSON: count, sum, min, max, mean, p50, p90, p99 (seconds)."""
        empty = self.count == 0
        return {
            "count": self.count,
            "sum_s": self.sum,
            "min_s": None if empty else self.min,
            "max_s": None if empty else self.max,
            "mean_s": None if empty else self.mean,
            "p50_s": None if empty else self.quantile(0.5),
            "p90_s": None if empty else self.quantile(0.9),
            "p99_s": None if empty else self.quantile(0.99),
        }


class LinkStats:
    """Counters of one node's link (or of a shared medium), modelled seconds throughout.

    Frames are application messages; fragments are what went on air. `collisions` and
    `busy_s` are kept by a `Medium`: `collisions` counts collided transmissions (a frame
    that is retried after a collision counts once per collided try), `drops["collision"]`
    the frames given up after the profile's retries, so `drops["collision"] <= collisions`.
    `with_media` adds a set of media's counters to the nodes' (whose own are 0).
    `keep_samples` bounds the raw delays each histogram keeps (the first N).
    """

    __slots__ = (
        "airtime_s",
        "busy_s",
        "bytes_sent",
        "collisions",
        "drops",
        "fragments_sent",
        "frames_delivered",
        "frames_received",
        "frames_sent",
        "keep_samples",
        "rx_delay",
        "tx_delay",
    )

    def __init__(self, *, keep_samples: int = 0) -> None:
        self.keep_samples = keep_samples
        self.frames_sent = 0
        self.fragments_sent = 0
        self.bytes_sent = 0
        self.airtime_s = 0.0
        self.frames_received = 0
        self.frames_delivered = 0
        self.collisions = 0
        self.busy_s = 0.0
        self.drops: dict[str, int] = dict.fromkeys(DROP_CAUSES, 0)
        self.tx_delay = DelayHistogram(keep_samples=keep_samples)
        self.rx_delay = DelayHistogram(keep_samples=keep_samples)

    @property
    def dropped(self) -> int:
        """Frames dropped, all causes."""
        return sum(self.drops.values())

    @classmethod
    def merged(cls, stats: Iterable[LinkStats]) -> LinkStats:
        """One LinkStats holding the sum of several (histograms merged too)."""
        items = list(stats)
        out = cls(keep_samples=max((s.keep_samples for s in items), default=0))
        for s in items:
            out.frames_sent += s.frames_sent
            out.fragments_sent += s.fragments_sent
            out.bytes_sent += s.bytes_sent
            out.airtime_s += s.airtime_s
            out.frames_received += s.frames_received
            out.frames_delivered += s.frames_delivered
            out.collisions += s.collisions
            out.busy_s += s.busy_s
            for cause, n in s.drops.items():
                out.drops[cause] = out.drops.get(cause, 0) + n
            out.tx_delay.merge(s.tx_delay)
            out.rx_delay.merge(s.rx_delay)
        return out

    def with_media(self, media: Iterable[Any]) -> LinkStats:
        """Add the collisions and busy time of each distinct `Medium` in `media` (None
        ignored) to these counters; returns self."""
        seen: set[int] = set()
        for medium in media:
            if medium is None or id(medium) in seen:
                continue
            seen.add(id(medium))
            self.collisions += medium.stats.collisions
            self.busy_s += medium.stats.busy_s
        return self

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict of every counter and both histogram summaries."""
        return {
            "frames_sent": self.frames_sent,
            "fragments_sent": self.fragments_sent,
            "bytes_sent": self.bytes_sent,
            "airtime_s": self.airtime_s,
            "frames_received": self.frames_received,
            "frames_delivered": self.frames_delivered,
            "collisions": self.collisions,
            "busy_s": self.busy_s,
            "drops": dict(self.drops),
            "tx_delay": self.tx_delay.as_dict(),
            "rx_delay": self.rx_delay.as_dict(),
        }
