"""A gateway: the node of one site that takes its robots' StateReports, checks them as the
coordinator does, and sends the coordinator one PartialDensity a round (docs/distributed.md).

Its site's members are the mission's robots of that site (ids 1..`robots`, robot i in
site i mod `sites`) less those the coordinator's last RoundUpdate excluded, and a late
joiner of the site once it reports: the coordinator's own membership, without a watch on
the swarm's liveliness (Zenoh's cost of a token grows with its watchers: 10 000 tokens
reached one watcher in 4.7 s and each of nine in 50 s, docs/distributed.md, "Gateway
mode at scale"). It follows the rounds by the coordinator's RoundUpdates, and sends
round k's partial once every member of its site has reported round k, or `wait_s` wall
seconds after round k began at the coordinator: the coordinator's round deadline less
the partials' leg (`coordinator.frames.gateway_timing`), so that a site with a report
lost still sends the others in time; on the ideal radio, which loses nothing, `wait_s`
wall seconds after the round's last report (the coordinator's stall wait). When round k
began it reckons back from the RoundUpdate of round k - 1 (the MissionStart for round
0), heard `heard_s` after it at most; without one (the radio lost it), from the round's
first report, `first_s` after it at most, and never before its own partial of round k -
1: an early guess, which costs a late report at worst, not the site's whole partial. Its
partials go on its backhaul bus (the link behind the gateway), the robots' reports come
in on its radio bus.

In a secure swarm (a bus with frame tags) the gateway takes over the coordinator's trust
checks for its site: its bus checks each report's MAC with the robot's key (the gateway
holds its site's robots' keys, and no other's) before anything here sees it, and a token
alone admits nobody, as at the coordinator (`coordinator.trust`): a robot of the site is a
member once its token is alive (a secure gateway watches the liveliness) and the gateway
has taken a tagged StatusUpdate of it. A revoked robot leaves at the next round.
"""

from __future__ import annotations

import asyncio
import logging
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from coordinator.partials import gamma_sum, partial_message, site_sums
from coordinator.trust import TrustGate
from protocol import (
    Encoding,
    MissionStart,
    RoundUpdate,
    StateReport,
    StatusUpdate,
    gateway_id,
    keys,
    site_of,
)

if TYPE_CHECKING:
    from protocol import Envelope
    from qswarm_net.transport import Bus, MembershipEvent

__all__ = ["GATEWAY_REFUSED", "Gateway", "GatewayConfig", "gateway_id"]

log = logging.getLogger("coordinator.gateway")

GATEWAY_REFUSED: tuple[str, ...] = (
    "stale", "wrong_encoding", "non_member", "duplicate", "sender_mismatch",
)
"""A gateway's counters of StateReports it refused, by reason, as the coordinator's."""


@dataclass(frozen=True, slots=True)
class GatewayConfig:
    """A gateway's settings: its `site` of `sites`, the mission's encoding, arena and target
    (m), the cloud's sighting threshold, and `wait_s`, wall seconds a round waits for its
    site's reports after it began at the coordinator; `heard_s` and `first_s`, the most
    wall seconds after that that its RoundUpdate and its first report reach the gateway;
    `max_members`, the robots a secure gateway remembers as heard or with a token, as the
    coordinator's `max_members`; `robots`, the mission's robots (ids 1..robots), the
    members a gateway starts with; `quiet`, on a radio that loses nothing (`ideal`),
    `wait_s` counts from the round's last report instead, as the coordinator's stall wait:
    the site's reports are waited for while they keep coming, however loaded the host."""

    site: int
    sites: int
    encoding: str
    arena: tuple[float, float]
    target: tuple[float, float]
    sighting: float = 0.95
    wait_s: float = 10.0
    heard_s: float = 0.0
    first_s: float = 0.0
    max_members: int = 65_535
    robots: int = 0
    quiet: bool = False


class _Round:
    """One round's reports at a gateway, in arrays that grow by doubling: ids, states
    (n, d), positions (n, 2), proximities; `seen` the ids, for the duplicate check."""

    def __init__(self, d: int, capacity: int) -> None:
        capacity = max(capacity, 8)
        self.n = 0
        self.ids = np.empty(capacity, dtype=np.uint32)
        self.psis = np.empty((capacity, d), dtype=np.complex128)
        self.xy = np.empty((capacity, 2), dtype=np.float64)
        self.proximity = np.empty(capacity, dtype=np.float64)
        self.seen: set[int] = set()
        self.first: float | None = None
        self.last: float | None = None  # loop time of the latest report

    def add(self, robot_id: int, psi: np.ndarray, x: float, y: float, proximity: float) -> None:
        n = self.n
        if n == self.ids.shape[0]:
            grow = 2 * n
            self.ids = np.resize(self.ids, grow)
            self.psis = np.resize(self.psis, (grow, self.psis.shape[1]))
            self.xy = np.resize(self.xy, (grow, 2))
            self.proximity = np.resize(self.proximity, grow)
        self.ids[n] = robot_id
        self.psis[n] = psi
        self.xy[n] = (x, y)
        self.proximity[n] = proximity
        self.seen.add(robot_id)
        self.n = n + 1

    def sorted(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ids, states, positions, proximities) in ascending id order, one array each."""
        order = np.argsort(self.ids[: self.n], kind="stable")
        return (self.ids[order], self.psis[order], self.xy[order], self.proximity[order])


class Gateway:
    """Site `config.site`'s gateway on `bus`, its radio (a bus opened with role None and
    node id `gateway_id(site)`), sending its partials on `backhaul` (a bus of the same node
    id on the backhaul's link; default `bus`). `await run()` serves until `stop()`;
    `counters` holds the refused reports by GATEWAY_REFUSED reason and "partials", the
    partials sent."""

    def __init__(self, bus: Bus, config: GatewayConfig, *, backhaul: Bus | None = None
                 ) -> None:
        self.bus = bus
        self.backhaul = backhaul if backhaul is not None else bus
        self.config = config
        self.encoding = Encoding.from_label(config.encoding)
        self.counters: Counter[str] = Counter()
        self.round_k = 0
        self._rounds: dict[int, _Round] = {}
        self._done: dict[int, np.ndarray] = {}  # round -> its reporters' states, for the rate
        self._rate: tuple[int, float, int] = (0, 0.0, 0)
        self._members: set[int] = set()
        self._excluded: set[int] = set()  # the site's robots the last RoundUpdate excluded
        self._began: tuple[int, float] = (-1, 0.0)  # (round, loop time its start was heard)
        self._sent_at: float | None = None  # loop time of the last partial sent
        self._wake = asyncio.Event()
        self._stop = asyncio.Event()
        self.listening = asyncio.Event()
        self.on_partial: Callable[[int], None] | None = None
        """Called with the round after each partial is sent (the process's status)."""
        secure = getattr(bus, "authenticated", False)
        self.trust = TrustGate(config.max_members) if secure else None
        """A secure swarm's admission of the site's robots; None without frame tags."""

    def stop(self) -> None:
        """End `run()`."""
        self._stop.set()
        self._wake.set()

    def _mine(self, robot_id: int) -> bool:
        return int(site_of(robot_id, self.config.sites)) == self.config.site

    def _on_member(self, event: MembershipEvent) -> None:
        """A token of the site's (secure swarms): a member once its tagged status is in."""
        trust = self.trust
        if trust is None or event.role != "robot" or not self._mine(event.node_id):
            return
        if trust.token(event.node_id, event.joined) and event.joined:
            self._members.add(event.node_id)
        elif not event.joined:
            self._members.discard(event.node_id)
        self._wake.set()

    def _on_heard(self, env: Envelope, key: str) -> None:
        """A robot's tagged StatusUpdate (secure swarms): with its token, it is a member."""
        sender = env.sender
        trust = self.trust
        if trust is not None and self._mine(sender) and trust.heard(sender):
            self._members.add(sender)
            self._wake.set()

    def _on_report(self, env: Envelope, key: str) -> None:
        report: StateReport = env.message  # type: ignore[assignment]
        sender = env.sender
        if not self._mine(sender):
            return  # another site's robot: its own gateway takes it
        if not key.endswith(f"/{sender}"):
            self.counters["sender_mismatch"] += 1
            return
        if report.encoding is not self.encoding:
            self.counters["wrong_encoding"] += 1
            return
        if sender not in self._members:
            if self.trust is not None or sender in self._excluded:
                self.counters["non_member"] += 1
                return
            self._members.add(sender)  # a late joiner of the site
        if report.round not in (self.round_k, self.round_k + 1):
            self.counters["stale"] += 1
            return
        pending = self._rounds.get(report.round)
        if pending is None:
            pending = self._rounds[report.round] = _Round(self.encoding.dim,
                                                          len(self._members))
        if sender in pending.seen:
            self.counters["duplicate"] += 1
            return
        pending.add(sender, report.amplitudes, report.x, report.y, report.proximity)
        pending.last = asyncio.get_running_loop().time()
        if pending.first is None:
            pending.first = pending.last
        self._wake.set()

    def _on_update(self, env: Envelope, key: str) -> None:
        m: RoundUpdate = env.message  # type: ignore[assignment]
        if env.sender != 0:
            return
        if self.trust is None:
            self._follow_membership(m.excluded)
        states = self._done.pop(m.round, None)
        if states is not None:
            total = gamma_sum(states, m.target_psi, m.distance,
                              (m.gamma_min, m.kappa, m.gamma_max))
            self._rate = (m.round, total, int(states.shape[0]))
        for old in [r for r in self._done if r < m.round]:
            del self._done[old]
        if m.round + 1 >= self.round_k and m.round + 1 > self._began[0]:
            self._began = (m.round + 1, asyncio.get_running_loop().time())
        if m.round + 1 > self.round_k:  # the coordinator is ahead: follow it
            self.round_k = m.round + 1
            for old in [r for r in self._rounds if r < self.round_k]:
                del self._rounds[old]
            self._wake.set()

    def _follow_membership(self, excluded: np.ndarray) -> None:
        """The coordinator's membership for this site: who it now excludes leaves, who it
        excluded before and no longer does is back (array work, no loop over the site)."""
        cfg = self.config
        mine = excluded[site_of(excluded, cfg.sites) == cfg.site]
        now = set(mine.tolist())
        if now == self._excluded:
            return
        self._members |= self._excluded - now
        self._members -= now
        self._excluded = now
        self._wake.set()

    def _on_start(self, env: Envelope, key: str) -> None:
        if env.sender == 0 and type(env.message) is MissionStart and self._began[0] < 0:
            self._began = (0, asyncio.get_running_loop().time())
            self._wake.set()

    async def run(self) -> None:
        """Serve the site until `stop()`."""
        bus, swarm, cfg = self.bus, self.bus.swarm, self.config
        trust = self.trust
        if trust is None:
            unwatch = None
            self._members = set(range(cfg.site or cfg.sites, cfg.robots + 1, cfg.sites))
        else:
            unwatch = bus.watch_members(self._on_member)
            self._members = {i for i in bus.members()
                             if self._mine(i) and trust.token(i, True)}
        subs = [
            bus.subscribe(keys.family_pattern(swarm, "quantum"), self._on_report,
                          kinds=(StateReport,)),
            bus.subscribe(keys.update_key(swarm, None), self._on_update, kinds=(RoundUpdate,)),
            bus.subscribe(keys.global_key(swarm), self._on_start, kinds=(MissionStart,)),
        ]
        if trust is not None:  # a token admits nobody: a robot's tagged status does
            subs.append(bus.subscribe(keys.family_pattern(swarm, "status"), self._on_heard,
                                      kinds=(StatusUpdate,)))
        self.listening.set()
        loop = asyncio.get_running_loop()
        try:
            while not self._stop.is_set():
                pending = self._rounds.get(self.round_k)
                wait = None
                if pending is not None and pending.n:
                    complete = (pending.n >= len(self._members)
                                and self._members <= pending.seen)
                    assert pending.first is not None and pending.last is not None
                    since = (pending.last if self.config.quiet
                             else self._start(pending.first))
                    left = since + self.config.wait_s - loop.time()
                    if complete or left <= 0:
                        await self._send(self.round_k, pending)
                        continue
                    wait = left
                self._wake.clear()
                try:
                    async with asyncio.timeout(wait):
                        await self._wake.wait()
                except TimeoutError:
                    pass
        finally:
            if unwatch is not None:
                unwatch()
            for sub in subs:
                sub.close()

    def _start(self, first: float) -> float:
        """When the round being collected began at the coordinator, loop time (at the
        latest: an early guess only shortens the wait)."""
        cfg = self.config
        if self._began[0] == self.round_k:
            return self._began[1] - cfg.heard_s
        start = first - cfg.first_s
        if self._sent_at is not None:
            start = max(start, self._sent_at)
        return start

    async def _send(self, k: int, pending: _Round) -> None:
        """Round k's partial from `pending` (array sums, no loop over the robots); the
        gateway moves on to round k + 1."""
        cfg = self.config
        ids, psis, xy, prox = pending.sorted()
        sums = site_sums(self.encoding, psis, xy, prox, arena=cfg.arena, target=cfg.target,
                         sighting=cfg.sighting)
        message = partial_message(k, cfg.site, self.encoding, ids, sums, self._rate)
        del self._rounds[k]
        if self.trust is not None:  # the deny list, once a round: revoked robots leave
            self._members -= self.bus.revoked()
        self._sent_at = asyncio.get_running_loop().time()
        self._done[k] = psis
        self.round_k = k + 1
        if await self.backhaul.publish(message):
            self.counters["partials"] += 1
        else:
            self.counters["partial_dropped"] += 1
        if self.on_partial is not None:
            self.on_partial(k)

    def status(self) -> dict:
        """What the gateway's queryable answers: its site, the round it collects, its
        members, and its counters."""
        cfg = self.config
        return {"site": cfg.site, "sites": cfg.sites, "round": self.round_k,
                "members": len(self._members), "counters": dict(self.counters)}
