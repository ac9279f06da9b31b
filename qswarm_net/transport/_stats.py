"""Counters and latency histograms of one node's bus, mergeable across a swarm."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

from qswarm_net.transport._latency import LatencyHistogram

REJECTION_CAUSES: tuple[str, ...] = (
    "malformed", "future_stamp", "expired_stamp", "sender_mismatch", "stale", "handler_error",
)
"""Why a bus refuses a frame that arrived (docs/transport.md, "Bad input")."""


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
    latency_ms: dict[str, LatencyHistogram] = field(default_factory=dict)

    def record_latency(self, family: str, value_ms: float) -> None:
        histogram = self.latency_ms.get(family)
        if histogram is None:
            histogram = self.latency_ms[family] = LatencyHistogram()
        histogram.add(value_ms)

    @classmethod
    def merged(cls, many: Iterable[BusStats]) -> BusStats:
        """One BusStats that adds up several (latency histograms added bucket by bucket)."""
        out = cls()
        for stats in many:
            out.sent.update(stats.sent)
            out.delivered.update(stats.delivered)
            out.rejected.update(stats.rejected)
            out.dropped.update(stats.dropped)
            for family, histogram in stats.latency_ms.items():
                pooled = out.latency_ms.get(family)
                if pooled is None:
                    pooled = out.latency_ms[family] = LatencyHistogram()
                pooled.merge(histogram)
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
                family: histogram.percentiles()
                for family, histogram in sorted(self.latency_ms.items())
                if histogram.count
            },
        }
