"""The shared radio channel of a swarm split over processes: what `qswarm channel` runs.

One service per swarm holds the swarm's `ChannelModel` (one `Medium`, a `TxShaper` per
sending node) on a `HorizonClockLoop` that trails the real clock by `lag_s`: every
frame a process submits within that lag is decided in modelled time, in order, as if all
senders lived in one process (docs/links.md). The service answers on `info` with the
swarm's clock (modelled t = 0 is its start), so that every process stamps frames on one
clock. In a secure swarm it is the node `channel`, and a client may submit only for its
own node (robot-ID for robot ID, coordinator for node 0), or a host (host-K) for the robots
the secure folder gives it.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Awaitable, Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from protocol import ProtocolError, gateway_id, keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._assembly import mission_link
from qswarm_net.swarm._join import join_session
from qswarm_net.swarm._mission import Mission
from qswarm_net.transport import CLOCK_STALL_S, SessionConfig

if TYPE_CHECKING:
    from qswarm_net.links import ChannelModel, LinkProfile
    from qswarm_net.transport import SwarmSession

T = TypeVar("T")
log = logging.getLogger(__name__)

DEFAULT_LAG_S = 0.05
"""Real seconds the channel's decisions trail the real clock: longer than a frame's trip
from any process to the service (~0.1-5 ms on one machine) plus the stalls of a busy
process's event loop (tens of ms on a loaded 2-core machine)."""
LAG_RANGE = (1e-3, 10.0)
COORDINATOR_NODE = 0
IDLE_STEP_S = 0.05
"""Real seconds the permit moves at most when no participant has a timer: the clocks follow
the real clock in steps while the swarm waits for something from outside."""


def scaled_lag(time_scale: float) -> float:
    """The channel lag `qswarm launch` gives its service: DEFAULT_LAG_S of modelled time
    (real s = modelled / time scale, at least LAG_RANGE[0]), so that the lag adds the same
    modelled time to a round at every time scale; a host too slow for it makes frames
    late (counted), not a different channel."""
    return min(max(DEFAULT_LAG_S / time_scale, LAG_RANGE[0]), LAG_RANGE[1])


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """The channel of `mission`'s link (with its time scale and seed) for the swarm of
    `session`. `secure`: clients are node names and submit for their own node only, a
    host of `hosts` (name -> its robot ids, the secure folder's) for its robots."""

    session: SessionConfig
    mission: Mission
    lag_s: float = DEFAULT_LAG_S
    secure: bool = False
    hosts: Mapping[str, tuple[int, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from qswarm_net.checks import check_number

        check_number("channel-lag", self.lag_s, lo=LAG_RANGE[0], hi=LAG_RANGE[1])

    def profile(self) -> LinkProfile:
        """The link profile with the swarm's time scale and seed; ConfigError for `ideal`
        (nothing on it contends, waits or is lost: there is no channel to share)."""
        link = mission_link(self.mission)
        if link.is_ideal:
            raise ConfigError("link", "the ideal link has no radio channel to share: give a "
                                      "profile with delay, loss or contention")
        return link


@dataclass(slots=True)
class ChannelReport:
    """What the channel carried: frames submitted, late ones, refused or malformed batches,
    batches whose tags did not hold (by cause, a secure swarm), and the senders' link
    counters with the medium's collisions and busy time."""

    link: str
    lag_s: float
    frames: int = 0
    late: int = 0
    malformed: int = 0
    refused: int = 0
    rejected_by_cause: dict = field(default_factory=dict)
    senders: int = 0
    clients: list[str] = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    cpu_s: float = 0.0
    ticks: int = 0
    clock_stalls: int = 0

    def as_dict(self) -> dict:
        from qswarm_net.provenance import provenance
        from qswarm_net.swarm._result import SCHEMA_VERSION

        return {"schema": SCHEMA_VERSION, "provenance": provenance(), "role": "channel",
                "link": self.link, "lag_s": self.lag_s, "frames": self.frames,
                "late": self.late, "malformed": self.malformed, "refused": self.refused,
                "rejected_by_cause": self.rejected_by_cause,
                "senders": self.senders, "clients": self.clients, "cpu_s": self.cpu_s,
                "ticks": self.ticks, "clock_stalls": self.clock_stalls,
                "link_stats": self.stats}


def _client_nodes(client: str, hosts: Mapping[str, tuple[int, ...]]) -> frozenset[int]:
    """The nodes a secure client may submit for: its own (a robot, the coordinator, a
    gateway), a host's robots (`hosts`, from the secure folder), none for any other name."""
    from qswarm_net.security import parse_node

    try:
        node = parse_node(client)
    except ConfigError:
        return frozenset()
    if node.role == "coordinator":
        return frozenset((COORDINATOR_NODE,))
    if node.role == "host":
        return frozenset(hosts.get(client, ()))
    if node.role == "gateway":
        assert node.site is not None
        return frozenset((gateway_id(node.site),))
    return frozenset(()) if node.robot_id is None else frozenset((node.robot_id,))


@dataclass(slots=True)
class _Participant:
    """A client on the lockstep clock: its last report, and the batches between us."""

    seq: int = 0
    next_s: float = math.inf
    sent: int = 0             # job batches it says it put
    received: int = 0         # grant batches it says it took
    batches_in: int = 0       # job batches that reached the service
    batches_out: int = 0      # grant batches the service put to it
    heard: float = 0.0        # monotonic time of its last report
    absent: bool = False      # stalled past CLOCK_STALL_S: not waited for until it reports


class LockstepClock:
    """One modelled clock for the service and every client on a `HorizonClockLoop`.

    The service moves the permit (the instant no clock may pass) to the earliest next timer
    of itself and of every participant, and only once each participant has answered the
    latest tick with nothing in flight either way, and no grant went out since the tick
    before it (a grant's fragments are put before their sender's next report, so they have
    reached every receiver before the receivers answer the tick after it: one router
    delivers a session's messages in order). Hosts then take no modelled time, and the
    channel a swarm over processes models does not depend on the time scale (docs/links.md,
    "One clock across processes").
    """

    def __init__(self, loop: Any, send_tick: Callable[[str, tuple[int, float]], None]) -> None:
        self.loop = loop
        self._send_tick = send_tick
        self.parts: dict[str, _Participant] = {}
        self.seq = 1  # a newcomer has seen tick 0: it is sent the current one at once
        self.permit = 0.0
        self.activity = 0            # grant batches with answers put so far
        self._activity_at = (0, 0)   # activity at the tick before last and at the last
        self._waiting_since: float | None = None
        self.ticks = 0
        self.stalls = 0

    def on_batch(self, client: str, clock: tuple | None) -> None:
        """A job batch from `client` came in, with its clock report or none."""
        part = self.parts.get(client)
        if part is not None and clock is not None and clock[2] < part.sent:
            del self.parts[client]  # its counts went back: a new process of that name
            part = None
        if part is None:
            if clock is None or clock[4]:
                return
            if not self.parts:  # the first participant: the clock is held from here (a
                # service that has just started is still before the swarm's t = 0)
                self.permit = max(self.loop.time(), 0.0)
                self.loop.permit = self.permit
            part = self.parts[client] = _Participant(batches_in=clock[2] - 1)
        part.batches_in += 1
        if clock is None:
            return
        seq, next_s, part.sent, part.received, leaving = clock
        if leaving:
            del self.parts[client]
            if not self.parts:
                self.loop.permit = math.inf
            return
        part.seq, part.next_s = seq, math.inf if next_s is None else next_s
        part.heard, part.absent = time.monotonic(), False
        if seq < self.seq:  # it has not seen the latest tick (a newcomer): send it again
            self._tick_one(client, part)

    def on_grants(self, client: str) -> None:
        part = self.parts.get(client)
        if part is not None:
            part.batches_out += 1
        self.activity += 1

    def _stalled(self, client: str, part: _Participant, now: float) -> None:
        """`part` did not answer in CLOCK_STALL_S: one heard of lately may have lost a
        batch on the way (a router restarted), so take its counts as they are and tick it
        again; one silent for twice as long is not waited for until it reports."""
        if now - part.heard < 2 * CLOCK_STALL_S:
            log.warning("the lockstep clock takes %s's counts (batches %d of %d in, %d of "
                        "%d out): a batch was lost", client, part.batches_in, part.sent,
                        part.received, part.batches_out)
            part.batches_in, part.batches_out = part.sent, part.received
            self._tick_one(client, part)
            return
        part.absent = True
        log.warning("the lockstep clock goes on without %s: no answer to tick %d in %g s",
                    client, self.seq, CLOCK_STALL_S)

    def _tick_one(self, client: str, part: _Participant) -> None:
        part.batches_out += 1
        self._send_tick(client, (self.seq, self.permit))

    def _fresh(self, part: _Participant) -> bool:
        return (part.seq == self.seq and part.sent == part.batches_in
                and part.received == part.batches_out)

    def on_idle(self, next_due: float) -> None:
        """The service's loop is about to wait, its next timer at `next_due`: move the
        permit if every participant is done up to it."""
        parts = [p for p in self.parts.values() if not p.absent]
        if not parts:
            self.loop.permit = math.inf
            return
        waiting = [(c, p) for c, p in self.parts.items() if not p.absent and not self._fresh(p)]
        if waiting:
            now = time.monotonic()
            if self._waiting_since is None:
                self._waiting_since = now
            elif now - self._waiting_since > CLOCK_STALL_S:
                for client, part in waiting:
                    self._stalled(client, part, now)
                self.stalls += len(waiting)
                self._waiting_since = None
                if all(p.absent for p in self.parts.values()):
                    self.loop.permit = math.inf
            return
        self._waiting_since = None
        permit = self.permit
        if self.loop.permit < permit:  # every participant is on the new permit: so is the
            self.loop.permit = permit  # service (a message from outside the channel that a
            return                     # client handled before the tick came is not late)
        if (next_due <= permit or any(p.next_s <= permit for p in parts)
                or self.loop.time() < permit):
            return  # work left at or before the permit, or the real clock is not there yet
        if self.activity != self._activity_at[0]:
            self._tick(permit)  # grants went out: one more answer from everyone first
            return
        # at most a step past the real clock: what a client starts on a message from outside
        # the channel (a robot joining) cannot run far ahead of the service
        step = max(self.loop.wall_horizon() + IDLE_STEP_S, permit)
        self._tick(min(next_due, min(p.next_s for p in parts), step))

    def _tick(self, permit: float) -> None:
        self._activity_at = (self._activity_at[1], self.activity)
        self.seq += 1
        self.ticks += 1
        self.permit = permit
        for client, part in self.parts.items():  # an absent one too: it rejoins on it
            self._tick_one(client, part)


class ChannelService:
    """The service's receiver of job batches and sender of answers (on its loop)."""

    off_loop = False

    def __init__(self, session: SwarmSession, model: ChannelModel, *, secure: bool,
                 hosts: Mapping[str, tuple[int, ...]] | None = None) -> None:
        self.session = session
        self.model = model
        self.secure = secure
        self._hosts = dict(hosts or {})
        self._may: dict[str, frozenset[int]] = {}  # client -> the nodes it may submit for
        self.malformed = 0
        self.refused = 0
        self.clients: set[str] = set()
        self._mtu = model.profile.max_payload_bytes
        self._on_air: dict[str, list[Any]] = {}
        self._done: dict[str, list[Any]] = {}
        self._flush_due = False
        self._auth = session.commons.auth
        self._window = None if self._auth is None else self._auth.window()
        self.clock: LockstepClock | None = None
        loop = asyncio.get_running_loop()
        if hasattr(loop, "idle_hook"):
            self.clock = LockstepClock(loop, self._put_tick)
            loop.idle_hook = self.clock.on_idle

    @property
    def rejected(self) -> dict[str, int]:
        """Job batches whose tags did not hold, by cause."""
        return dict(sorted(self.session.commons.rejected.items()))

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        from qswarm_net.transport import decode_job_batch

        if self._window is not None:
            verdict = self._window.admit(key, payload, attachment)
            if type(verdict) is str:
                self.session.commons.rejected[verdict] += 1
                return
        client = key.rsplit("/", 1)[1]
        try:
            jobs, clock = decode_job_batch(payload, mtu=self._mtu)
        except ProtocolError:
            self.malformed += 1
            return
        if self.clock is not None:
            self.clock.on_batch(client, clock)
        if self.secure:
            may = self._may.get(client)
            if may is None:
                may = self._may[client] = _client_nodes(client, self._hosts)
            if not all(job[0] in may for job in jobs):
                self.refused += 1
                return
        self.clients.add(client)
        submit = self.model.submit
        for node, job_id, arrival_s, sizes in jobs:
            submit(node, arrival_s, sizes, self._on_air_of(client, node, job_id),
                   self._done_of(client, node, job_id))

    def _on_air_of(self, client: str, node: int, job_id: int) -> Callable[[int, float], None]:
        def on_air(index: int, end_s: float) -> None:
            self._on_air.setdefault(client, []).append((node, job_id, index, end_s))
            self._schedule_flush()
        return on_air

    def _done_of(self, client: str, node: int, job_id: int) -> Callable[[str | None, float],
                                                                          None]:
        def on_done(cause: str | None, airtime_s: float) -> None:
            self._done.setdefault(client, []).append((node, job_id, cause, airtime_s))
            self._schedule_flush()
        return on_done

    def _schedule_flush(self) -> None:
        if not self._flush_due:
            self._flush_due = True
            asyncio.get_running_loop().call_soon(self._flush)

    def _flush(self) -> None:
        """Send each client what was decided at this instant, in one batch."""
        from qswarm_net.transport import encode_grants

        self._flush_due = False
        on_air, done = self._on_air, self._done
        self._on_air, self._done = {}, {}
        if self.session.closed:
            return
        for client in on_air.keys() | done.keys():
            self._put_grants(client, encode_grants(on_air.get(client, []),
                                                   done.get(client, [])))
            if self.clock is not None:
                self.clock.on_grants(client)

    def _put_tick(self, client: str, tick: tuple[int, float]) -> None:
        from qswarm_net.transport import encode_grants

        if not self.session.closed:
            self._put_grants(client, encode_grants([], [], tick))

    def _put_grants(self, client: str, batch: bytes) -> None:
        key = keys.channel_grant_key(self.session.swarm, client)
        auth = self._auth
        self.session.put_raw(key, batch, attachment=None if auth is None
                             else auth.seal_named(key, batch))


async def serve_channel(config: ChannelConfig, stop: asyncio.Event, *,
                        on_ready: Callable[[str], None] | None = None) -> ChannelReport:
    """Model the swarm's channel until `stop` is set; what it carried.

    Runs on a `HorizonClockLoop` (`run_channel` makes one); the swarm's modelled t = 0 is
    that loop's time 0. Raises ConfigError for a bad config, JoinError if Zenoh fails.
    """
    from qswarm_net.links import ChannelModel, HorizonClockLoop
    from qswarm_net.transport import ChannelInfo

    loop = asyncio.get_running_loop()
    if not isinstance(loop, HorizonClockLoop):
        raise ConfigError("loop", "the channel service runs on a HorizonClockLoop "
                                  "(use run_channel)")
    link = config.profile()
    epoch_ns = time.time_ns() - round((time.monotonic() - loop.origin) * 1e9)
    info = ChannelInfo(link.name, link.time_scale, link.seed, epoch_ns, loop.lag_s,
                       lockstep=True).encode()
    model = ChannelModel(link)
    report = ChannelReport(link=link.name, lag_s=loop.lag_s)
    async with join_session(config.session) as session:
        service = ChannelService(session, model, secure=config.secure, hosts=config.hosts)
        session.add_receiver(keys.channel_job_pattern(session.swarm), service, batched=True)
        session.declare_queryable(keys.channel_info_key(session.swarm), lambda: info)
        if on_ready is not None:
            on_ready(link.name)
        try:
            await stop.wait()
        finally:
            await model.close()
            report.frames, report.late = model.frames, model.late
            report.malformed, report.refused = service.malformed, service.refused
            report.rejected_by_cause = service.rejected
            report.senders = model.senders
            report.clients = sorted(service.clients)
            report.stats = model.node_stats().as_dict()
            report.cpu_s = time.process_time()
            if service.clock is not None:
                report.ticks, report.clock_stalls = service.clock.ticks, service.clock.stalls
                loop.idle_hook = None
    return report


def run_channel(work: Callable[[], Awaitable[T]], *, lag_s: float) -> T:
    """Run the coroutine `work()` on a new `HorizonClockLoop` trailing by `lag_s`."""
    from qswarm_net.links import HorizonClockLoop

    origin = time.monotonic()
    with asyncio.Runner(loop_factory=lambda: HorizonClockLoop(origin, lag_s)) as runner:
        return runner.run(work())  # type: ignore[arg-type]


__all__ = ["DEFAULT_LAG_S", "ChannelConfig", "ChannelReport", "ChannelService", "LockstepClock",
           "run_channel", "scaled_lag", "serve_channel"]
