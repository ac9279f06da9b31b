"""Counters and latency samples of one node's bus, mergeable across a swarm."""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

LATENCY_RESERVOIR = 50_000  # samples kept per family; beyond that, reservoir sampling

REJECTION_CAUSES: tuple[str, ...] = (
    "malformed", "future_stamp", "expired_stamp", "sender_mismatch", "stale", "handler_error",
)
"""Why a bus refuses a frame that arrived (docs/transport.md, "Bad input")."""


@dataclass(slots=True)
class LatencySamples:
    """Latency samples of one family in milliseconds, bounded by reservoir sampling."""

    samples: list[float] = field(default_factory=list)
    seen: int = 0
    _rng: random.Random = field(default_factory=lambda: random.Random(0))

    def add(self, value_ms: float) -> None:
        self.seen += 1
        if len(self.samples) < LATENCY_RESERVOIR:
            self.samples.append(value_ms)
            return
        slot = self._rng.randrange(self.seen)
        if slot < LATENCY_RESERVOIR:
            self.samples[slot] = value_ms

    def percentiles(self, qs: Iterable[float] = (50, 90, 99)) -> dict[str, float]:
        """`{"p50": ..., "p90": ..., "p99": ...}` in milliseconds (empty when no sample)."""
        if not self.samples:
            return {}
        values = np.percentile(np.asarray(self.samples), list(qs))
        return {f"p{q:g}": float(v) for q, v in zip(qs, values, strict=True)}


@dataclass(slots=True)
class BusStats:
    """What one node's bus saw: frames sent and delivered per family, rejections, drops.

    `rejected` counts frames that arrived and were refused, by `REJECTION_CAUSES`
    (`malformed`: not a valid frame; `future_stamp` / `expired_stamp`: a stamp outside the
    freshness window; `sender_mismatch`: a sender its key does not name; `stale`: a
    replayed or out-of-order frame; `handler_error`: the handler raised). `dropped` counts
    frames lost on the way, by cause; the link's own causes are merged in by `snapshot`.
    """

    sent: Counter = field(default_factory=Counter)
    delivered: Counter = field(default_factory=Counter)
    rejected: Counter = field(default_factory=Counter)
    dropped: Counter = field(default_factory=Counter)
    latency_ms: dict[str, LatencySamples] = field(default_factory=dict)

    def record_latency(self, family: str, value_ms: float) -> None:
        samples = self.latency_ms.get(family)
        if samples is None:
            samples = self.latency_ms[family] = LatencySamples()
        if len(samples.samples) < LATENCY_RESERVOIR:  # the common case, inlined
            samples.seen += 1
            samples.samples.append(value_ms)
        else:
            samples.add(value_ms)

    @classmethod
    def merged(cls, many: Iterable[BusStats]) -> BusStats:
        """One BusStats that adds up several (latency samples pooled, still bounded)."""
        out = cls()
        for stats in many:
            out.sent.update(stats.sent)
            out.delivered.update(stats.delivered)
            out.rejected.update(stats.rejected)
            out.dropped.update(stats.dropped)
            for family, samples in stats.latency_ms.items():
                pooled = out.latency_ms.setdefault(family, LatencySamples())
                room = LATENCY_RESERVOIR - len(pooled.samples)
                pooled.samples.extend(samples.samples[:room])
                pooled.seen += min(room, len(samples.samples))
                for value in samples.samples[room:]:
                    pooled.add(value)
                pooled.seen += samples.seen - len(samples.samples)
        return out

    def as_dict(self) -> dict:
        """The counters as plain JSON-able data (`latency_ms` as per-family percentiles)."""
        return {
            "sent": sum(self.sent.values()),
            "delivered": sum(self.delivered.values()),
            "rejected": dict(sorted(self.rejected.items())),
            "dropped": dict(sorted(self.dropped.items())),
            "sent_by_family": dict(sorted(self.sent.items())),
            "delivered_by_family": dict(sorted(self.delivered.items())),
            "latency_ms": {
                family: samples.percentiles()
                for family, samples in sorted(self.latency_ms.items())
                if samples.samples
            },
        }
