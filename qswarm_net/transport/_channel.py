"""A process's senders on the swarm's shared radio channel (a `qswarm channel` service).

When a swarm is split over processes, one service models its radio channel
(`qswarm_net.links.ChannelModel`). Each process has one `ChannelClient` per session: its
nodes' `ChannelTx` submit every frame (node, arrival time on the swarm's modelled clock,
fragment sizes) on `qswarm-channel/<s>/job/<client>`, batched per turn of the event
loop, and the service answers on
`.../grant/<client>` when each fragment's exchange ended, or why the frame was dropped;
the sender then puts the fragment on Zenoh. The wire format is msgpack arrays of version 2
(version 1, the same without the clock fields, is still read):

    job batch    [2, [[node, job, arrival_s, [size, ...]], ...], clock]
    grant batch  [2, [[node, job, index, end_s], ...], [[node, job, cause, airtime_s], ...],
                  tick]
    info         {"version": 2, "link", "time_scale", "seed", "epoch_ns", "lag_s", "lockstep"}

`cause` is None for a frame that went out, else a drop cause (`links.DROP_CAUSES`).
`clock` and `tick` are None, or the lockstep clock (docs/links.md, "One clock across
processes"): a client on a `HorizonClockLoop` reports `[seq, next_s, sent, received,
leaving]` each time its loop is about to wait (the last tick it saw, its next timer in
real seconds since the epoch or None, the job batches it sent counting this one, the grant
batches it received), and the service's `[seq, permit_s]` holds every client's clock at
`permit_s` until the service knows that nothing can come before. Malformed batches are
counted and dropped on either side. In a secure swarm every batch
carries an auth block in its attachment (`qswarm_net.transport._auth`): a job batch signed
by the node its client names, a grant batch and the info reply signed by the channel
service; a batch whose tag does not hold is counted by cause (`SessionCommons.rejected`,
`ChannelReport.rejected_by_cause`) and dropped, so a router cannot forge a grant.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import math
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import msgpack

from protocol import ProtocolError, keys
from qswarm_net.errors import ExitCode, LinkError, TransportError
from qswarm_net.links import Fragmenter

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, LinkStats

__all__ = [
    "WIRE_VERSION",
    "ChannelClient",
    "ChannelError",
    "ChannelInfo",
    "ChannelTimeoutError",
    "ChannelTx",
    "Clock",
    "Tick",
    "connect_channel",
    "decode_grant_batch",
    "decode_grants",
    "decode_job_batch",
    "decode_jobs",
    "encode_grants",
    "encode_jobs",
]

log = logging.getLogger(__name__)

WIRE_VERSION = 2
READ_VERSIONS = (1, 2)
CLOCK_STALL_S = 3.0
"""Real seconds either side of the lockstep clock waits for the other: the service for a
client's report, a client held at its permit for a tick. Past it the service goes on
without that client, and the client runs free, until they hear each other again."""
PERMIT_EPS_S = 1e-9
"""A permit reaches this far past its instant: the offset between a client's loop time and
the swarm's epoch is not exact in floating point (the medium's instants are 1 ns wide)."""
MAX_FRAGMENTS = 65_535
MAX_JOBS = 65_536
"""Most entries one batch may hold."""

Job = tuple[int, int, float, list[int]]          # node, job, arrival_s, sizes
OnAirGrant = tuple[int, int, int, float]          # node, job, index, end_s
DoneGrant = tuple[int, int, "str | None", float]  # node, job, cause, airtime_s
Clock = tuple[int, "float | None", int, int, bool]  # seq, next_s, sent, received, leaving
Tick = tuple[int, float]                          # seq, permit_s


class ChannelHost(Protocol):
    """What a client uses of its session (a `SwarmSession` is one)."""

    @property
    def swarm(self) -> str: ...

    @property
    def closed(self) -> bool: ...

    @property
    def commons(self) -> Any: ...

    def add_receiver(self, keyexpr: str, receiver: Any, *, batched: bool = False) -> None: ...

    def remove_receiver(self, keyexpr: str, receiver: Any) -> None: ...

    def put_raw(self, key: str, payload: bytes, *, attachment: bytes | None = None) -> None: ...

    async def get(self, selector: str, *, timeout: float = 2.0) -> list[bytes]: ...


class ChannelError(TransportError):
    """The shared channel's service models another link, time scale or seed (ExitCode.CONFIG)."""

    exit_code = ExitCode.CONFIG


class ChannelTimeoutError(ChannelError, TimeoutError):
    """No channel service answered in time (ExitCode.UNREACHABLE, as for a swarm that did not
    join)."""

    exit_code = ExitCode.UNREACHABLE


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """What a channel service announces: its link profile and the swarm's clock.

    Modelled time 0 is the wall-clock instant `epoch_ns` (ns since the Unix epoch);
    `lag_s` is how far (real seconds) the service's decisions trail the real clock;
    `lockstep`: the service holds the clocks of clients on a `HorizonClockLoop`.
    """

    link: str
    time_scale: float
    seed: int
    epoch_ns: int
    lag_s: float
    lockstep: bool = False

    def encode(self) -> bytes:
        return msgpack.packb({"version": WIRE_VERSION, "link": self.link,
                              "time_scale": self.time_scale, "seed": self.seed,
                              "epoch_ns": self.epoch_ns, "lag_s": self.lag_s,
                              "lockstep": self.lockstep})

    @classmethod
    def decode(cls, payload: bytes) -> ChannelInfo:
        """Raises ProtocolError for anything that is not a version-2 channel info."""
        try:
            d = msgpack.unpackb(payload)
        except Exception as err:
            raise ProtocolError("channel", f"info is not msgpack ({err})") from err
        if not isinstance(d, dict) or d.get("version") != WIRE_VERSION:
            raise ProtocolError("channel", f"info of an unknown version: {d!r:.80}")
        try:
            info = cls(str(d["link"]), float(d["time_scale"]), int(d["seed"]),
                       int(d["epoch_ns"]), float(d["lag_s"]), bool(d["lockstep"]))
        except (KeyError, TypeError, ValueError) as err:
            raise ProtocolError("channel", f"info lacks or garbles {err}") from err
        return info


def _is_uint32(v: Any) -> bool:
    return type(v) is int and 0 <= v < 2**32


def _is_time(v: Any) -> bool:
    return type(v) is float and math.isfinite(v) and v >= 0.0


def encode_jobs(jobs: list[Job], clock: Clock | None = None) -> bytes:
    return msgpack.packb([WIRE_VERSION, jobs, clock], use_bin_type=True)


def _is_clock(c: Any) -> bool:
    return (isinstance(c, list) and len(c) == 5 and _is_uint32(c[0])
            and (c[1] is None or _is_time(c[1])) and _is_uint32(c[2]) and _is_uint32(c[3])
            and type(c[4]) is bool)


def decode_jobs(payload: bytes, *, mtu: int | None) -> list[Job]:
    """The jobs of one batch (`decode_job_batch` without its clock)."""
    return decode_job_batch(payload, mtu=mtu)[0]


def decode_job_batch(payload: bytes, *, mtu: int | None) -> tuple[list[Job], Clock | None]:
    """The jobs and the clock report of one batch; ProtocolError names what is wrong with
    a malformed one.

    A fragment size must be 1..`mtu` bytes (in a secure swarm a fragment and its auth
    block: a sender cuts at the MTU less the block); any positive size when `mtu` is None.
    """
    try:
        batch = msgpack.unpackb(payload, use_list=True)
    except Exception as err:
        raise ProtocolError("channel", f"job batch is not msgpack ({err})") from err
    if not (isinstance(batch, list) and len(batch) in (2, 3) and batch[0] in READ_VERSIONS
            and len(batch) == batch[0] + 1
            and isinstance(batch[1], list) and len(batch[1]) <= MAX_JOBS):
        raise ProtocolError("channel", "job batch is not [2, [jobs], clock]")
    clock = batch[2] if len(batch) == 3 else None
    if clock is not None and not _is_clock(clock):
        raise ProtocolError("channel", "clock is not [seq, next_s, sent, received, leaving]:"
                                       f" {clock!r:.80}")
    limit = mtu if mtu is not None else 2**32
    for job in batch[1]:
        if not (isinstance(job, list) and len(job) == 4 and _is_uint32(job[0])
                and _is_uint32(job[1]) and _is_time(job[2]) and isinstance(job[3], list)
                and 1 <= len(job[3]) <= MAX_FRAGMENTS
                and all(type(n) is int and 1 <= n <= limit for n in job[3])):
            raise ProtocolError("channel", f"job is not [node, job, arrival_s, [sizes 1..{limit}]]:"
                                           f" {job!r:.80}")
    return batch[1], None if clock is None else tuple(clock)  # type: ignore[return-value]


def encode_grants(on_air: list[OnAirGrant], done: list[DoneGrant],
                  tick: Tick | None = None) -> bytes:
    return msgpack.packb([WIRE_VERSION, on_air, done, tick], use_bin_type=True)


def decode_grants(payload: bytes) -> tuple[list[OnAirGrant], list[DoneGrant]]:
    """The answers of one batch (`decode_grant_batch` without its tick)."""
    on_air, done, _ = decode_grant_batch(payload)
    return on_air, done


def decode_grant_batch(payload: bytes) -> tuple[list[OnAirGrant], list[DoneGrant],
                                                 Tick | None]:
    """The answers and the tick of one batch; ProtocolError for a malformed one."""
    from qswarm_net.links import DROP_CAUSES

    try:
        batch = msgpack.unpackb(payload, use_list=True)
    except Exception as err:
        raise ProtocolError("channel", f"grant batch is not msgpack ({err})") from err
    if not (isinstance(batch, list) and len(batch) in (3, 4) and batch[0] in READ_VERSIONS
            and len(batch) == batch[0] + 2
            and isinstance(batch[1], list) and isinstance(batch[2], list)):
        raise ProtocolError("channel", "grant batch is not [2, [on air], [done], tick]")
    tick = batch[3] if len(batch) == 4 else None
    if tick is not None and not (isinstance(tick, list) and len(tick) == 2
                                 and _is_uint32(tick[0]) and _is_time(tick[1])):
        raise ProtocolError("channel", f"tick is not [seq, permit_s]: {tick!r:.80}")
    for g in batch[1]:
        if not (isinstance(g, list) and len(g) == 4 and _is_uint32(g[0]) and _is_uint32(g[1])
                and type(g[2]) is int and 0 <= g[2] < MAX_FRAGMENTS and _is_time(g[3])):
            raise ProtocolError("channel", f"grant is not [node, job, index, end_s]: {g!r:.80}")
    for d in batch[2]:
        if not (isinstance(d, list) and len(d) == 4 and _is_uint32(d[0]) and _is_uint32(d[1])
                and (d[2] is None or d[2] in DROP_CAUSES or d[2] == "closed")
                and _is_time(d[3])):
            raise ProtocolError("channel", f"done is not [node, job, cause, airtime_s]: {d!r:.80}")
    return batch[1], batch[2], None if tick is None else (tick[0], tick[1])


class _Job:
    """One frame in the service's hands: its answers, in the order they came."""

    __slots__ = ("answers", "waiter")

    def __init__(self) -> None:
        self.answers: deque[tuple] = deque()
        self.waiter: asyncio.Future[None] | None = None

    def add(self, answer: tuple) -> None:
        self.answers.append(answer)
        waiter = self.waiter
        if waiter is not None and not waiter.done():
            waiter.set_result(None)

    async def next(self) -> tuple:
        while not self.answers:
            self.waiter = asyncio.get_running_loop().create_future()
            try:
                await self.waiter
            finally:
                self.waiter = None
        return self.answers.popleft()


class ChannelClient:
    """The nodes of one session on the shared channel: submits their frames and routes
    the service's answers (built by `connect_channel`; use on the session's loop).

    `malformed` counts answer batches that could not be read; `closed` ones end every
    frame still waiting (their `send` returns False). On a `HorizonClockLoop`, with a
    service that keeps the lockstep clock, it holds the loop at the service's permit and
    reports what the loop does next each time it is about to wait.
    """

    off_loop = False  # answers are handled on the event loop

    def __init__(self, session: ChannelHost, profile: LinkProfile, info: ChannelInfo,
                 client: str) -> None:
        self.session = session
        self.profile = profile
        self.info = info
        self.client = client
        self.malformed = 0
        loop = asyncio.get_running_loop()
        self._loop = loop
        # the loop time of modelled t = 0, from the service's wall-clock epoch (on a model
        # clock, from the real clock it follows: it may stand behind it now)
        real_now = getattr(loop, "wall_horizon", loop.time)()
        self.epoch = real_now - (time.time_ns() - info.epoch_ns) / 1e9
        self._job_key = keys.channel_job_key(session.swarm, client)
        self._grant_key = keys.channel_grant_key(session.swarm, client)
        self._jobs: dict[tuple[int, int], _Job] = {}
        self._pending: list[Job] = []
        self._pending_since = 0.0
        self._flush_after = info.lag_s / 4
        self._ids = itertools.count()
        self._closed = False
        self._auth = session.commons.auth
        self._window = None if self._auth is None else self._auth.window()
        self._sent = 0       # job batches put, clock reports included
        self._received = 0   # grant batches taken, ticks included
        self._seq = 0        # the last tick seen
        self._reported: tuple | None = None
        self._last_tick = time.monotonic()
        self._free = False   # released from a permit the service did not move (CLOCK_STALL_S)
        self.stalls = 0
        """Times this process stopped waiting for the service's tick."""
        self.lockstep = info.lockstep and hasattr(loop, "idle_hook")
        session.add_receiver(self._grant_key, self)
        self.ticked: asyncio.Future[None] = loop.create_future()
        """Done at the service's first tick: the loop's clock is on the swarm's."""
        if self.lockstep:
            loop.idle_hook = self._on_idle  # type: ignore[attr-defined]
        else:
            self.ticked.set_result(None)

    def _on_idle(self, next_due: float, *, again: bool = False) -> None:
        """The loop is about to wait: tell the service what this process does next, unless
        it knows already (`again`: tell it anyway)."""
        loop = self._loop
        if (not self._free and next_due > loop.permit  # type: ignore[attr-defined]
                and time.monotonic() - self._last_tick > CLOCK_STALL_S):
            self._free = True  # the service is gone or cut off: run free, say so
            self.stalls += 1
            loop.permit = math.inf  # type: ignore[attr-defined]
            log.warning("no tick of the channel service's clock in %g s: this process runs "
                        "on its own clock until the service answers", CLOCK_STALL_S)
        next_s = None if next_due == math.inf else max(next_due - self.epoch, 0.0)
        if ((again or (self._seq, next_s, self._received, self._sent) != self._reported)
                and not self._closed and not self.session.closed):
            self._put_batch([], (self._seq, next_s, self._sent + 1, self._received, False))
            self._reported = (self._seq, next_s, self._received, self._sent)

    def _put_batch(self, jobs: list[Job], clock: Clock | None) -> None:
        batch = encode_jobs(jobs, clock)
        self._sent += 1
        auth = self._auth
        self.session.put_raw(self._job_key, batch, attachment=None if auth is None
                             else auth.seal_named(self._job_key, batch))

    def now(self) -> float:
        """The swarm's modelled clock, seconds."""
        return self.profile.real_to_modelled(self._loop.time() - self.epoch)

    def transmitter(self, node_id: int, stats: LinkStats) -> ChannelTx:
        """The radio of node `node_id` on this channel (a `TxShaper` stand-in)."""
        return ChannelTx(self, node_id, stats)

    def submit(self, node: int, arrival_s: float, sizes: list[int]) -> tuple[int, _Job]:
        """Send one frame to the service; its id and the handle its answers arrive on."""
        if self._closed:
            raise LinkError("the shared channel's client is closed")
        job_id = next(self._ids) & 0xFFFFFFFF
        job = self._jobs[(node, job_id)] = _Job()
        pending = self._pending
        pending.append((node, job_id, arrival_s, sizes))
        if len(pending) == 1:
            self._pending_since = self._loop.time()
            self._loop.call_soon(self._flush)
        elif self._loop.time() - self._pending_since > self._flush_after:
            self._flush()  # a long turn of the loop: do not let the first ones go late
        return job_id, job

    def _flush(self) -> None:
        """Send the frames submitted during this turn of the loop in one batch: they are
        stamped with their arrival time, so the wait for the turn's end costs nothing but
        some of the channel's lag (docs/links.md)."""
        pending, self._pending = self._pending, []
        if pending and not self._closed and not self.session.closed:
            for start in range(0, len(pending), MAX_JOBS):
                self._put_batch(pending[start:start + MAX_JOBS], None)

    def forget(self, node: int, job_id: int) -> None:
        self._jobs.pop((node, job_id), None)

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        if self._window is not None:
            verdict = self._window.admit(key, payload, attachment)
            if type(verdict) is str:
                self.session.commons.rejected[verdict] += 1
                return
        self._received += 1
        try:
            on_air, done, tick = decode_grant_batch(payload)
        except ProtocolError:
            self.malformed += 1
            return
        if tick is not None and self.lockstep and tick[0] > self._seq:
            loop = self._loop
            permit = self.epoch + tick[1]
            if loop.time() < permit and (self._seq == 0 or loop.next_due() >= permit):
                # the swarm's clock is there, and nothing of ours comes before: go there now,
                # so that what this turn of the loop still hands over (a fragment another
                # process put at the permit) is handled at its instant
                loop.advance(permit - loop.time())  # type: ignore[attr-defined]
            if self._seq == 0 or self._free:  # onto the swarm's clock (again)
                loop.permit = permit + PERMIT_EPS_S  # type: ignore[attr-defined]
                self._free = False
                if not self.ticked.done():
                    self.ticked.set_result(None)
            self._seq = tick[0]
            self._last_tick = time.monotonic()
            loop.permit = max(loop.permit, permit + PERMIT_EPS_S)  # type: ignore[attr-defined]
        jobs = self._jobs
        for node, job_id, index, end_s in on_air:
            job = jobs.get((node, job_id))
            if job is not None:
                job.add((index, end_s))
        for node, job_id, cause, airtime_s in done:
            job = jobs.get((node, job_id))
            if job is not None:
                job.add((-1, cause, airtime_s))

    def close(self) -> None:
        """Stop: frames still waiting for the service end as dropped."""
        if self._closed:
            return
        if self.lockstep:  # the service stops waiting for this process; its loop runs free
            loop = self._loop
            loop.idle_hook = None  # type: ignore[attr-defined]
            loop.permit = math.inf  # type: ignore[attr-defined]
            if not self.session.closed:
                self._put_batch([], (self._seq, None, self._sent + 1, self._received, True))
        self._closed = True
        if not self.session.closed:
            self.session.remove_receiver(self._grant_key, self)
        for job in self._jobs.values():
            job.add((-1, "closed", 0.0))
        self._jobs.clear()


class ChannelTx:
    """One node's radio on the shared channel: `TxShaper.send` and `close`, with the
    queue, duty cycle, medium access and retries modelled by the service."""

    def __init__(self, client: ChannelClient, node_id: int, stats: LinkStats) -> None:
        self.client = client
        self.node_id = node_id
        self.stats = stats
        self.profile = client.profile
        self._fragmenter = Fragmenter(client.profile.max_payload_bytes)
        self._closed = False

    async def send(self, frame: bytes, put: Any, *, arrival_s: float | None = None,
                   extra_bytes: int = 0) -> bool:
        """As `TxShaper.send`: put(payload, attachment) per fragment once the channel
        carried it; False if the frame was dropped (counted in stats.drops by cause).
        `arrival_s`: when the frame reaches the radio, modelled, default now;
        `extra_bytes`: each fragment's auth block, kept back from the MTU and charged
        airtime."""
        if self._closed:
            raise LinkError("send on a closed shared-channel radio")
        pieces = self._fragmenter.pieces(frame, extra_bytes)
        client, stats, node = self.client, self.stats, self.node_id
        arrival = client.now() if arrival_s is None else arrival_s
        job_id, job = client.submit(node, arrival, [len(p) + extra_bytes for p, _ in pieces])
        end_s = arrival
        try:
            while True:
                answer = await job.next()
                if answer[0] < 0:
                    _, cause, airtime_s = answer
                    stats.airtime_s += airtime_s
                    if cause is not None:
                        if cause in stats.drops:
                            stats.drops[cause] += 1
                        return False
                    break
                index, end_s = answer
                if self._closed:
                    return False
                put(*pieces[index])
                stats.fragments_sent += 1
        finally:
            client.forget(node, job_id)
        stats.frames_sent += 1
        stats.bytes_sent += len(frame)
        stats.tx_delay.add(end_s - arrival)
        return True

    def close(self) -> None:
        """Later sends raise; a frame in progress puts nothing more."""
        self._closed = True


async def connect_channel(session: ChannelHost, profile: LinkProfile, *, client: str,
                          timeout: float) -> ChannelClient:
    """The session's client of the swarm's channel service, once it answers.

    Raises ChannelError if no service answers within `timeout` seconds, or if it models
    another link, time scale or seed than `profile`.
    """
    key = keys.channel_info_key(session.swarm)
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while True:
        replies = await session.get(key, timeout=min(1.0, max(timeout, 0.05)))
        for payload in replies:
            try:
                info = ChannelInfo.decode(payload)
            except ProtocolError:
                continue
            mismatch = [f"{name} {theirs!r} (this process: {ours!r})" for name, theirs, ours in (
                ("link", info.link, profile.name), ("time scale", info.time_scale,
                                                    profile.time_scale),
                ("seed", info.seed, profile.seed)) if theirs != ours]
            if mismatch:
                raise ChannelError("the channel service of swarm "
                                   f"{session.swarm!r} models another link: "
                                   + ", ".join(mismatch))
            channel = ChannelClient(session, profile, info, client)
            while not channel.ticked.done():  # on a lockstep clock: once this process's
                # clock is the swarm's; asked again while Zenoh may not yet route the
                # service's answer to this process's new subscriber
                await asyncio.wait([channel.ticked], timeout=0.2)
                if channel.ticked.done():
                    break
                if loop.time() >= deadline:
                    channel.close()
                    raise ChannelTimeoutError(
                        f"the channel service of swarm {session.swarm!r} did not bring this "
                        f"process onto its clock within {timeout:g} s")
                channel._on_idle(loop.next_due(), again=True)  # type: ignore[attr-defined]
            return channel
        if loop.time() >= deadline:
            raise ChannelTimeoutError(f"no channel service of swarm {session.swarm!r} answered on "
                               f"{key} within {timeout:g} s (start one with `qswarm channel`)")
        await asyncio.sleep(0.1)
