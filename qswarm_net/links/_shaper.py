"""The shapers between an agent and Zenoh: TxShaper (one node's radio), RxShaper (one receiver).

TX: fragment -> bounded FIFO queue -> duty-cycle wait -> medium access -> airtime (+ ACK,
retries on collision) -> put. RX: loss -> reassembly -> latency + jitter -> deliver.
Every delay is modelled seconds; the real wait is modelled / profile.time_scale.
"""

from __future__ import annotations

import asyncio
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from qswarm_net.errors import LinkError
from qswarm_net.links._fragment import Fragmenter, Reassembler, unpack_header
from qswarm_net.links._latency import LatencySampler
from qswarm_net.links._loss import LossModel
from qswarm_net.links._medium import CHANNEL_BUSY, Medium
from qswarm_net.links._profile import LinkProfile
from qswarm_net.links._random import ROLE_RX, ROLE_TX, SourceStream, node_rng, stream_key
from qswarm_net.links._stats import LinkStats
from qswarm_net.links._timer import ON_TIME_S, TimerSlack

MAX_SOURCES = 65_536
"""Sources one receiver keeps loss state for by default (a bus passes its session's
`max_sources`, which the runners size from the swarm); the least recently heard is
forgotten first."""

__all__ = ["ABANDONED", "RxShaper", "TxShaper"]

ABANDONED = "closed"
"""What `TxShaper.shape` returns for a frame cut short by `close()` (not a drop cause)."""

Put = Callable[[bytes, bytes | None], None]
OnAir = Callable[[int, float], None]
Deliver = Callable[[bytes], None]


def _wake(fut: asyncio.Future[None]) -> None:
    if not fut.done():
        fut.set_result(None)


def _wake_on_time(fut: asyncio.Future[None], loop: asyncio.AbstractEventLoop, when: float,
                  slack: TimerSlack) -> None:
    slack.observe(loop.time() - when)
    _wake(fut)


class TxShaper:
    """The sending side of one node's radio.

    `rng` defaults to one derived from (profile.seed, node_id). At most `max_queue` frames
    wait behind the one on air; more are dropped as queue_full. A frame whose duty-cycle
    wait would exceed `profile.duty_cycle_max_wait_s` is dropped as duty_cycle.
    Raises LinkError if the medium belongs to another profile's time scale.
    """

    def __init__(self, profile: LinkProfile, medium: Medium, *, node_id: int,
                 stats: LinkStats, rng: np.random.Generator | None = None,
                 max_queue: int = 64, slack: TimerSlack | None = None) -> None:
        if medium.profile.time_scale != profile.time_scale:
            raise LinkError(
                f"profile {profile.name!r} has time_scale {profile.time_scale}, its medium "
                f"{medium.profile.time_scale}; nodes of one medium share one time scale"
            )
        self.profile = profile
        self.medium = medium
        self.node_id = node_id
        self.stats = stats
        self._rng = rng if rng is not None else node_rng(profile.seed, node_id, ROLE_TX)
        self._max_queue = max_queue
        self._ideal = profile.is_ideal
        self._dc = profile.duty_cycle
        self._lock = asyncio.Lock()
        self._in_shaper = 0
        self._free_at = 0.0          # modelled: the radio may transmit again from here
        self._backlog_until = 0.0    # modelled: projected end of the queued duty-cycle time
        self._fragmenter = Fragmenter(profile.max_payload_bytes)
        self._sleep: tuple[asyncio.Future[None], asyncio.TimerHandle] | None = None
        self._closed = False
        self._airtime_cache: dict[int, float] = {}
        self._slack = slack if slack is not None else TimerSlack()
        self.carried_airtime_s = 0.0
        """The airtime of the frame `shape` returned last, modelled s."""

    def _airtime(self, n: int) -> float:
        air = self._airtime_cache.get(n)
        if air is None:
            air = self.profile.airtime(n)
            if len(self._airtime_cache) < 4096:
                self._airtime_cache[n] = air
        return air

    def _now(self, loop: asyncio.AbstractEventLoop) -> float:
        medium = self.medium
        if medium.epoch is None:
            medium.epoch = loop.time()
        return self.profile.real_to_modelled(loop.time() - medium.epoch)

    async def _sleep_until(self, loop: asyncio.AbstractEventLoop, modelled: float) -> None:
        epoch = self.medium.epoch
        assert epoch is not None
        when = epoch + self.profile.modelled_to_real(modelled)
        if when <= loop.time():
            return
        fut: asyncio.Future[None] = loop.create_future()
        handle = loop.call_at(self._slack.aim(when), _wake_on_time, fut, loop, when, self._slack)
        self._sleep = (fut, handle)
        try:
            await fut
        finally:
            handle.cancel()
            self._sleep = None

    async def send(self, frame: bytes, put: Put, *, arrival_s: float | None = None,
                   extra_bytes: int = 0) -> bool:
        """Carry one frame; call put(payload, attachment) once per fragment on success.

        attachment is None for an unfragmented frame, else a 9-byte fragment header.
        `arrival_s` (modelled) is when the frame reaches the radio, default now; a later
        one waits for it (a load generator that schedules frames ahead of their time).
        `extra_bytes`: what each fragment carries beside its payload (a secure swarm's auth
        block, `qswarm_net.transport`): the frame is cut at the MTU less it, so that what
        is on air fits the MTU, and it is charged airtime as payload bytes are.
        Returns False if the frame was dropped (counted in stats.drops by cause). The
        ideal profile calls put(frame, None) at once, without yielding.
        Raises LinkError after close(), for a frame needing more than 65 535 fragments,
        or for `extra_bytes` that leave no room in a fragment (`fragment_room`).
        """
        stats = self.stats
        if self._ideal:
            if self._closed:
                raise LinkError("send on a closed TxShaper")
            put(frame, None)
            stats.frames_sent += 1
            stats.fragments_sent += 1
            stats.bytes_sent += len(frame)
            return True
        if self._closed:
            raise LinkError("send on a closed TxShaper")
        pieces = self._fragmenter.pieces(frame, extra_bytes)

        def on_air(index: int, end_s: float) -> None:
            put(*pieces[index])

        return await self.shape([len(p) + extra_bytes for p, _ in pieces], on_air,
                                arrival_s=arrival_s) is None

    async def shape(self, sizes: list[int], on_air: OnAir, *,
                    arrival_s: float | None = None) -> str | None:
        """Carry one frame of fragments of `sizes` bytes (its split, in order): call
        on_air(index, end_s) as each fragment's exchange ends at modelled time end_s.

        The model without the bytes: `send` runs on it, and so does a shared channel's
        service (`qswarm_net.links.ChannelModel`) for senders in other processes.
        `arrival_s` (modelled) is when the frame reached the radio, default now. Returns
        None when the frame went out, else why not: a drop cause (counted in stats.drops)
        or ABANDONED (the shaper was closed). `carried_airtime_s` is then this frame's
        airtime (read it before the loop runs anything else: frames of one radio may wait
        for it concurrently).
        """
        if self._closed:
            raise LinkError("send on a closed TxShaper")
        self.carried_airtime_s = 0.0
        loop = asyncio.get_running_loop()
        now = self._now(loop)
        arrival = now if arrival_s is None else arrival_s
        if arrival > now:           # scheduled ahead: the frame reaches the radio then
            await asyncio.sleep(self.profile.modelled_to_real(arrival - now))
            if self._closed:
                return ABANDONED
        if self._in_shaper > self._max_queue:
            return self._drop("queue_full")
        if self._dc is not None:
            projected = max(arrival, self._backlog_until, self._free_at)
            if projected - arrival > self.profile.duty_cycle_max_wait_s:
                return self._drop("duty_cycle")
            self._backlog_until = projected + sum(self._airtime(n) for n in sizes) / self._dc
        self._in_shaper += 1
        try:
            async with self._lock:
                before = self.stats.airtime_s
                try:
                    return await self._carry(loop, sizes, arrival, on_air)
                finally:
                    self.carried_airtime_s = self.stats.airtime_s - before
        finally:
            self._in_shaper -= 1
            if self._in_shaper == 0:
                self._backlog_until = self._free_at   # forget what dropped frames booked

    async def _carry(self, loop: asyncio.AbstractEventLoop, sizes: list[int], arrival: float,
                     on_air: OnAir) -> str | None:
        stats = self.stats
        medium = self.medium
        retries = self.profile.retries
        dc = self._dc
        t = max(arrival, self._free_at)
        for index, size in enumerate(sizes):
            air = self._airtime(size)
            attempt = 0
            while True:
                if t > arrival:
                    await self._sleep_until(loop, t)
                    if self._closed:
                        return ABANDONED
                acc = medium.access(t, air, self._rng, node=self.node_id, attempt=attempt)
                while True:
                    if acc.outcome == CHANNEL_BUSY:
                        self._free_at = acc.end_s
                        return self._drop("channel_busy")
                    acc.waker = self._interrupt
                    await self._sleep_until(loop, acc.end_s)
                    if self._closed:
                        return ABANDONED
                    if not acc.preempted:
                        break
                    # another sender went first: carry on from when it took the slot
                    acc = medium.resume(acc, self._rng)
                stats.airtime_s += air
                self._free_at = acc.start_s + air / dc if dc is not None else acc.end_s
                if not medium.end(acc):
                    break
                attempt += 1
                if attempt > retries:
                    return self._drop("collision")
                t = max(acc.retry_s, self._free_at)
            on_air(index, acc.end_s)
            stats.fragments_sent += 1
            t = max(acc.end_s, self._free_at)
        stats.frames_sent += 1
        stats.bytes_sent += sum(sizes)
        stats.tx_delay.add(acc.end_s - arrival)
        return None

    def _drop(self, cause: str) -> str:
        self.stats.drops[cause] += 1
        return cause

    def _interrupt(self) -> None:
        """Wake the frame sleeping on the medium (it was preempted, or we are closing)."""
        if self._sleep is not None:
            fut, handle = self._sleep
            handle.cancel()
            _wake(fut)

    def close(self) -> None:
        """Stop: a frame in progress is abandoned (returns False); later sends raise."""
        self._closed = True
        self._interrupt()


class _Peer:
    """What a receiver keeps per source: its random stream and Gilbert-Elliott state."""

    __slots__ = ("bad", "stream")

    def __init__(self, stream: SourceStream) -> None:
        self.stream = stream
        self.bad: bool | None = None


class RxShaper:
    """The receiving side of one receiver (one subscription of one node).

    Loss and latency draws come from one stream per source, keyed by (profile.seed,
    node_id, source), or by a key drawn once from `rng` when given: a source's fate does
    not depend on how sources interleave, and two receivers of one node hearing
    different sources are independent. `loop` defaults to the running loop when the
    first timer is needed. `reserve`: the most bytes a sender keeps back from a fragment
    for its auth block (a secure swarm: `Reassembler`).
    """

    def __init__(self, profile: LinkProfile, *, node_id: int, stats: LinkStats,
                 rng: np.random.Generator | None = None,
                 loop: asyncio.AbstractEventLoop | None = None,
                 slack: TimerSlack | None = None, max_sources: int = MAX_SOURCES,
                 reserve: int = 0) -> None:
        self.profile = profile
        self.node_id = node_id
        self.stats = stats
        self._ideal = profile.is_ideal
        self._base_key = 0
        if not self._ideal:
            if rng is None:
                rng = node_rng(profile.seed, node_id, ROLE_RX)
            self._base_key = int(rng.integers(0, 2**63))
        self._peers: OrderedDict[str, _Peer] = OrderedDict()  # least recently heard first
        self.max_sources = max_sources
        self._loop = loop
        self._loss = LossModel(profile.loss)
        self._lossy = self._loss.active
        self._latency = LatencySampler(profile.latency, interval_s=profile.medium.interval_s)
        self._reassembler = Reassembler(mtu=profile.max_payload_bytes,
                                        max_partials=min(max_sources, 1024), reserve=reserve)
        self._timeout = profile.reassembly_timeout()
        self._timers: dict[object, asyncio.TimerHandle] = {}
        self._next_timer = 0
        self._closed = False
        self._slack = slack if slack is not None else TimerSlack()

    def _get_loop(self) -> asyncio.AbstractEventLoop:
        if self._loop is None:
            self._loop = asyncio.get_running_loop()
        return self._loop

    def receive(self, source: str, payload: bytes, attachment: bytes | None,
                deliver: Deliver) -> None:
        """Handle one payload that reached this receiver over Zenoh (call on the loop).

        `source` tells senders apart (loss state, reassembly). deliver(frame) is called
        after the sampled delay, at once for the ideal profile. Raises ProtocolError for
        an attachment that is not a fragment header.
        """
        if self._closed:
            return
        stats = self.stats
        stats.frames_received += 1
        if self._ideal:
            stats.frames_delivered += 1
            deliver(payload)
            return
        peers = self._peers
        peer = peers.get(source)
        if peer is None:
            if len(peers) >= self.max_sources:
                peers.popitem(last=False)  # a source heard again starts a fresh stream
            peer = peers[source] = _Peer(SourceStream(stream_key(self._base_key, source)))
        else:
            peers.move_to_end(source)
        if self._lossy:
            lost, peer.bad = self._loss.lost(peer.stream, peer.bad)
            if lost:
                stats.drops["loss"] += 1
                return
        if attachment is not None:
            message_id, index, count = unpack_header(attachment)
            frame = self._reassemble((source, message_id), index, count, payload)
            if frame is None:
                return
            payload = frame
        self._schedule(payload, deliver, peer.stream)

    def _schedule(self, frame: bytes, deliver: Deliver, stream: SourceStream) -> None:
        delay = self._latency.sample(stream)
        self.stats.rx_delay.add(delay)
        if delay <= 0.0:
            self.stats.frames_delivered += 1
            deliver(frame)
            return
        key = self._next_timer
        self._next_timer = key + 1
        loop = self._get_loop()
        when = loop.time() + self.profile.modelled_to_real(delay)
        self._timers[key] = loop.call_at(
            self._slack.aim(when), self._fire, key, frame, deliver, when
        )

    def _fire(self, key: int, frame: bytes, deliver: Deliver, when: float) -> None:
        self._slack.observe(self._get_loop().time() - when)
        del self._timers[key]
        self.stats.frames_delivered += 1
        deliver(frame)

    def _reassemble(self, key: tuple[str, int], index: int, count: int,
                    chunk: bytes) -> bytes | None:
        loop = self._get_loop()
        reassembler = self._reassembler
        evicted = reassembler.evicted
        frame = reassembler.add(key, index, count, chunk)
        if reassembler.evicted != evicted:
            self.stats.drops["reassembly_evicted"] += reassembler.evicted - evicted
        if frame is not None:
            partial_timer = self._timers.pop(_timer_key(key), None)
            if partial_timer is not None:
                partial_timer.cancel()
            return frame
        partial = self._reassembler.get(key)
        assert partial is not None
        partial.last = loop.time()
        tkey = _timer_key(key)
        if tkey not in self._timers:
            wait = self.profile.modelled_to_real(self._timeout)
            self._timers[tkey] = loop.call_later(wait, self._expire, key)
        return None

    def _expire(self, key: tuple[str, int]) -> None:
        """A message's reassembly timer: drop it unless a fragment came in meanwhile."""
        loop = self._get_loop()
        tkey = _timer_key(key)
        self._timers.pop(tkey, None)
        partial = self._reassembler.get(key)
        if partial is None:
            return
        wait = self.profile.modelled_to_real(self._timeout)
        remaining = partial.last + wait - loop.time()
        if remaining > ON_TIME_S:
            self._timers[tkey] = loop.call_later(remaining, self._expire, key)
            return
        self._reassembler.pop(key)
        self.stats.drops["reassembly_timeout"] += 1

    def close(self) -> None:
        """Cancel every pending delivery and reassembly timer; later payloads are ignored."""
        self._closed = True
        for handle in self._timers.values():
            handle.cancel()
        self._timers.clear()
        # A Reassembler is no dict (it has no __iter__): keys() is a list, safe to pop from.
        for key in self._reassembler.keys():  # noqa: SIM118
            self._reassembler.pop(key)


def _timer_key(key: tuple[str, int]) -> tuple[str, str, int]:
    return ("reassembly", key[0], key[1])
