"""Round trips on the coordinator's own clock: from a round's end (its updates go out) to
each robot's report of the next round. Unlike the stamp-based latency figures they need no
clock agreement between hosts (docs/distributed.md)."""

from __future__ import annotations

import asyncio
from typing import Any

from protocol import StateReport, keys
from qswarm_net.transport import LatencySamples


class RoundTrips:
    """Watches a coordinator's rounds and the robots' reports on an observer bus (no token,
    counters of its own) of the coordinator's session."""

    def __init__(self, session: Any) -> None:
        self._loop = asyncio.get_running_loop()
        self._ended: dict[int, float] = {}
        self.samples = LatencySamples()
        self._bus = session.open_bus(2**32 - 2, role=None)
        self._bus.subscribe(keys.family_pattern(session.swarm, "quantum"), self._on_report,
                            kinds=(StateReport,))

    def on_round(self, record: dict) -> None:
        """Call when round k ends (just before its updates are sent)."""
        self._ended[int(record["round"])] = self._loop.time()
        self._ended.pop(int(record["round"]) - 8, None)  # a few rounds back are enough

    def _on_report(self, env: Any, key: str) -> None:
        sent = self._ended.get(env.message.round - 1)
        if sent is not None:
            self.samples.add((self._loop.time() - sent) * 1e3)

    def as_dict(self) -> dict:
        """{p50, p90, p99} wall milliseconds and the number of reports measured."""
        return {**self.samples.percentiles(), "count": self.samples.seen}

    async def aclose(self) -> None:
        await self._bus.aclose()
