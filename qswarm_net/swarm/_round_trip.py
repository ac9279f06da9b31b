"""Round trips on the coordinator's own clock: from a round's end (its updates go out) to
each robot's report of the next round, as the coordinator takes it. Unlike the stamp-based
latency figures they need no clock agreement between hosts (docs/distributed.md)."""

from __future__ import annotations

import asyncio

from qswarm_net.transport import LatencyHistogram


class RoundTrips:
    """Fed by a coordinator's `on_round` and `on_report` callbacks."""

    def __init__(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._ended: dict[int, float] = {}
        self.samples = LatencyHistogram()

    def on_round(self, record: dict) -> None:
        """Call when round k ends (just before its updates are sent)."""
        self._ended[int(record["round"])] = self._loop.time()
        self._ended.pop(int(record["round"]) - 8, None)  # a few rounds back are enough

    def on_report(self, robot_id: int, round_k: int) -> None:
        """Call for each fresh report the coordinator takes (of round `round_k`)."""
        sent = self._ended.get(round_k - 1)
        if sent is not None:
            self.samples.add((self._loop.time() - sent) * 1e3)

    def as_dict(self) -> dict:
        """{p50, p90, p99} wall milliseconds and the number of reports measured."""
        return {**self.samples.percentiles(), "count": self.samples.count}
