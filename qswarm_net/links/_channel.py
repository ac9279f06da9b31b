"""One radio channel for senders in many processes: the model a channel service runs.

In one process every node's `TxShaper` shares one `Medium`. Across processes a single
service holds that medium and runs a `TxShaper` for each remote node, with the node's own
random stream (`node_rng(seed, node, ROLE_TX)`, as in one process). A sender says only
when a frame reached its radio (modelled seconds on the swarm's shared clock) and the
sizes of its fragments; the model answers when each fragment's exchange ended, or why the
frame was dropped. Contention is decided in modelled time: the service's loop is a
`HorizonClockLoop` that runs every event exactly at its due time, in order, a fixed lag
behind the real clock, so a frame that reached the service within the lag is decided as
if every sender lived in the service's process (docs/links.md, "One channel across
processes").
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from qswarm_net.links._medium import Medium
from qswarm_net.links._profile import LinkProfile
from qswarm_net.links._shaper import OnAir, TxShaper
from qswarm_net.links._stats import LinkStats
from qswarm_net.links._timer import ON_TIME_S, TimerSlack

__all__ = ["ChannelModel", "Done"]

Done = Callable[[str | None, float], None]
"""on_done(cause, airtime_s): cause None when the frame went out, else its drop cause (or
"closed", the model was closed first)."""


class _ExactTimers(TimerSlack):
    """No aiming early: on a horizon loop every timer runs exactly on time."""

    __slots__ = ()

    def observe(self, lateness: float) -> None:
        return None


class ChannelModel:
    """The shared channel of one link profile: a `Medium` and a `TxShaper` per node.

    Use it from the loop it models on (a `HorizonClockLoop`, time = real seconds since the
    swarm's epoch). `late` counts frames that reached the model after its clock had passed
    their arrival time (they are still carried, from their arrival time, but may miss a
    contention they should have seen); `frames` counts every frame submitted.
    """

    def __init__(self, profile: LinkProfile, *, max_queue: int = 64) -> None:
        self.profile = profile
        self.medium = Medium(profile, seed=profile.seed)
        self.medium.epoch = 0.0
        self.max_queue = max_queue
        self.frames = 0
        self.late = 0
        self._senders: dict[int, TxShaper] = {}
        self._tasks: set[asyncio.Task] = set()
        self._slack = _ExactTimers()
        self._closed = False

    @property
    def senders(self) -> int:
        """Nodes that have sent on the channel so far."""
        return len(self._senders)

    def node_stats(self) -> LinkStats:
        """The sum of every sender's counters, with the medium's collisions and busy time."""
        out = LinkStats.merged(tx.stats for tx in self._senders.values())
        out.collisions = self.medium.stats.collisions
        out.busy_s = self.medium.stats.busy_s
        return out

    def submit(self, node: int, arrival_s: float, sizes: list[int], on_air: OnAir,
               on_done: Done) -> None:
        """Carry a frame of fragments `sizes` that reached `node`'s radio at modelled
        `arrival_s`: on_air(index, end_s) per fragment, then on_done(cause, airtime_s)."""
        if self._closed:
            return
        loop = asyncio.get_running_loop()
        self.frames += 1
        when = self.profile.modelled_to_real(arrival_s)
        if when < loop.time() - ON_TIME_S:  # a lockstep clock's instants, up to rounding
            self.late += 1
        when = max(when, loop.time())
        loop.call_at(when, self._start, node, arrival_s, sizes, on_air, on_done)

    def _sender(self, node: int) -> TxShaper:
        tx = self._senders.get(node)
        if tx is None:
            tx = self._senders[node] = TxShaper(
                self.profile, self.medium, node_id=node, stats=LinkStats(),
                max_queue=self.max_queue, slack=self._slack)
        return tx

    def _start(self, node: int, arrival_s: float, sizes: list[int], on_air: OnAir,
               on_done: Done) -> None:
        if self._closed:
            return
        task = asyncio.ensure_future(self._carry(self._sender(node), arrival_s, sizes,
                                                 on_air, on_done))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    @staticmethod
    async def _carry(tx: TxShaper, arrival_s: float, sizes: list[int], on_air: OnAir,
                     on_done: Done) -> None:
        cause = await tx.shape(sizes, on_air, arrival_s=arrival_s)
        on_done(cause, tx.carried_airtime_s)  # one node's frames may be queued together

    async def close(self) -> None:
        """Abandon the frames in progress and stop taking new ones."""
        self._closed = True
        for tx in self._senders.values():
            tx.close()
        tasks = list(self._tasks)
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
