"""One process's traffic counters, with latency as mergeable histograms."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from qswarm_net.transport import BusStats, SwarmSession


def process_stats(buses: Iterable[Any], sessions: Iterable[SwarmSession]) -> dict:
    """Counters of `buses` (`Bus` objects, open or closed) and of `sessions` (their bridges,
    and the query replies and channel batches they refused): `Swarm.stats()`'s dict plus
    `latency_histograms` ({family: sparse bucket counts})."""
    from qswarm_net.links import LinkStats

    buses = list(buses)
    merged = BusStats.merged(bus.stats for bus in buses)
    links = LinkStats.merged(bus.link_stats for bus in buses).with_media(
        getattr(bus, "medium", None) for bus in buses)
    merged.dropped.update({cause: n for cause, n in links.drops.items() if n})
    sessions = set(sessions)
    for session in sessions:
        merged.rejected.update(session.commons.rejected)
    bridge = sum(session.bridge_dropped for session in sessions)
    if bridge:
        merged.dropped["bridge_full"] += bridge
    out = merged.as_dict()
    out["link"] = links.as_dict()
    out["latency_histograms"] = {
        family: histogram.sparse()
        for family, histogram in sorted(merged.latency_ms.items())
        if histogram.count
    }
    return out
