"""A node's bus: typed publish and subscribe through its radio link, presence, counters."""

from __future__ import annotations

import asyncio
import inspect
import itertools
import logging
import threading
import time
from collections.abc import Awaitable, Callable, Sequence
from typing import TYPE_CHECKING, Any

from protocol import Envelope, ProtocolError, encode, keys
from protocol.registry import FAMILY_OF_KIND
from qswarm_net.errors import TransportError
from qswarm_net.transport._bus_host import BusHost, SessionCommons
from qswarm_net.transport._intake import LocalPut
from qswarm_net.transport._membership import MembershipEvent
from qswarm_net.transport._stats import BusStats

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, Medium, RxShaper

log = logging.getLogger("qswarm_net.transport")

Handler = Callable[[Envelope, str], Any]

_FAMILY_NAME: dict[int, str] = {kind: family.value for kind, family in FAMILY_OF_KIND.items()}
"""Kind code -> the family name the counters are kept under."""


def _short_tags(link: LinkProfile) -> bool:
    """Whether a link's frames are small enough for 4-byte MACs (LoRa, BLE, ZigBee)."""
    from qswarm_net.transport._auth import SHORT_TAG_MTU

    mtu = link.max_payload_bytes
    return mtu is not None and mtu <= SHORT_TAG_MTU


class Subscription:
    """One handler on one key expression of one node (or on several exact keys:
    `Bus.subscribe_keys`); `close()` stops it.

    Each subscription is its own receiver on the link: loss, latency and reassembly are
    decided for it alone, and it rejects malformed and stale frames on its own. Stale
    means not newer, by (stamp_ns, seq), than the last frame of the same kind from the same
    sender on the same key: a replay, or a frame overtaken by a newer one of its kind
    (link jitter may reorder frames; one kind never vetoes another). `FrameOrder` also
    refuses stamps beyond the session's freshness window and senders their key does not
    name, and bounds what it remembers.

    `off_loop` subscriptions (thread-safe handlers on the `ideal` link) are run by the
    session's intake on Zenoh's thread; the others on the event loop. The bus gives a
    subscription everything it uses when it makes it.
    """

    __slots__ = ("_commons", "_guard", "_handler", "_lag_ns", "_lock", "_ms_per_ns", "_order",
                 "_release", "_rx", "_spawn", "_stats", "active", "keyexpr", "keys", "kinds",
                 "off_loop")

    def __init__(
        self,
        keyexpr: str,
        handler: Handler,
        kinds: frozenset[int] | None,
        *,
        stats: BusStats,
        lock: threading.Lock,
        commons: SessionCommons,
        ms_per_ns: float,
        rx: RxShaper | None,
        spawn: Callable[[Awaitable[Any]], None],
        release: Callable[[Subscription], None],
        off_loop: bool,
        keys: tuple[str, ...] | None = None,
    ) -> None:
        self.keyexpr = keyexpr
        self.keys = (keyexpr,) if keys is None else keys  # what it is a receiver of
        self.kinds = kinds
        self.off_loop = off_loop and rx is None  # a shaped link needs the loop's timers
        self.active = True
        self._handler = handler
        self._stats = stats
        self._lock = lock
        self._commons = commons
        self._ms_per_ns = ms_per_ns
        self._rx = rx
        self._spawn = spawn
        self._release = release
        self._order = commons.frame_order()
        # a secure swarm's tags are checked first, before the link model draws anything
        self._guard = None if commons.auth is None else commons.auth.window(
            short=rx is not None and _short_tags(rx.profile))
        # frames through a shared channel reach Zenoh its lag after their modelled time
        # (docs/links.md): that is the swarm's timeline, not latency
        channel = commons.channel
        self._lag_ns = 0 if channel is None else round(channel.info.lag_s * 1e9)

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        """A sample reached this receiver over Zenoh (on the loop, or on the intake thread
        when `off_loop`)."""
        guard = self._guard
        if guard is not None:
            verdict = guard.admit(key, payload, attachment)
            if type(verdict) is str:
                with self._lock:
                    self._stats.rejected[verdict] += 1
                return
            attachment = verdict[0]
        rx = self._rx
        if rx is None:
            self._on_frame(key, payload)
            return
        try:
            rx.receive(key, payload, attachment, lambda frame: self._on_frame(key, frame))
        except ProtocolError as err:  # a fragment header that is not one
            self._reject_malformed(key, err)

    def _reject_malformed(self, key: str, err: ProtocolError) -> None:
        with self._lock:
            self._stats.rejected["malformed"] += 1
        self._commons.note_malformed(key, err)

    def _on_frame(self, key: str, frame: bytes) -> None:
        if not self.active:
            return
        try:
            env = self._commons.decode(frame)
        except ProtocolError as err:
            self._reject_malformed(key, err)
            return
        kind = env.kind
        if self.kinds is not None and kind not in self.kinds:
            return
        stats = self._stats
        now_ns = time.time_ns()
        with self._lock:
            refused = self._order.admit(key, env.sender, kind, env.stamp_ns, env.seq, now_ns)
            if refused is not None:
                stats.rejected[refused] += 1
                return
            family = _FAMILY_NAME[kind]
            stats.delivered[family] += 1
            stats.record_latency(family, (now_ns - env.stamp_ns - self._lag_ns)
                                 * self._ms_per_ns)
        try:
            result = self._handler(env, key)
        except Exception:
            if self.active:  # not a handler cut short by its bus closing (off the loop)
                self._handler_failed(env)
            return
        if result is not None and inspect.isawaitable(result):
            if not self.off_loop:
                self._spawn(result)
                return
            if inspect.iscoroutine(result):
                result.close()
            self._handler_failed(env, "returned an awaitable off the event loop")

    def _handler_failed(self, env: Envelope, what: str = "failed") -> None:
        with self._lock:
            self._stats.rejected["handler_error"] += 1
        log.error("handler for %s %s on a %s", self.keyexpr, what, type(env.message).__name__,
                  exc_info=what == "failed")

    def close(self) -> None:
        """Stop delivering to this handler."""
        self._release(self)

    def detach(self) -> None:
        """Stop at once and release the receive shaper (called by the bus that owns it)."""
        self.active = False
        if self._rx is not None:
            self._rx.close()


class Listener:
    """`async for env, key in bus.listen(keyexpr):` — a subscription read as an iterator.

    It holds at most `maxsize` undelivered messages; beyond that it drops the newest and
    counts `dropped["listener_full"]`.
    """

    def __init__(self, bus: Bus, keyexpr: str, maxsize: int, kinds: tuple[type, ...] | None):
        self._queue: asyncio.Queue[tuple[Envelope, str]] = asyncio.Queue(maxsize)
        self._count_drop = bus.count_drop
        self._sub = bus.subscribe(keyexpr, self._put, kinds=kinds)

    def _put(self, env: Envelope, key: str) -> None:
        try:
            self._queue.put_nowait((env, key))
        except asyncio.QueueFull:
            self._count_drop("listener_full")

    def __aiter__(self) -> Listener:
        return self

    async def __anext__(self) -> tuple[Envelope, str]:
        return await self._queue.get()

    async def get(self, timeout: float | None = None) -> tuple[Envelope, str]:
        """The next message; raises TimeoutError after `timeout` seconds."""
        async with asyncio.timeout(timeout):
            return await self._queue.get()

    def close(self) -> None:
        self._sub.close()

    def __enter__(self) -> Listener:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Bus:
    """One node (robot, coordinator or observer) on a shared `SwarmSession`.

    Publications go through the node's transmit shaper (airtime, medium access, duty cycle,
    fragmentation) before Zenoh; every subscription has its own receive shaper (loss,
    latency, reassembly) after Zenoh. On the `ideal` link both are skipped. In a secure
    swarm (the session's `FrameAuth`) every sample is tagged as it goes out and checked as
    it comes in, before the receive shaper (`qswarm_net.transport._auth`).
    """

    def __init__(
        self,
        session: BusHost,
        node_id: int,
        *,
        link: LinkProfile | None,
        medium: Medium | None,
        role: str | None,
        keep_link_samples: int = 0,
        announce: bool = True,
    ) -> None:
        from qswarm_net.links import LinkStats, TxShaper, profile

        if not 0 <= node_id < 2**32:
            raise TransportError(f"node id {node_id} is not in 0..2**32-1")
        if role not in ("robot", "coordinator", None):
            raise TransportError(f"role {role!r} is not 'robot', 'coordinator' or None")
        self._session = session
        self._commons = session.commons
        self._auth = self._commons.auth
        self.node_id = node_id
        self.swarm = session.swarm
        self.role = role
        self.link = link if link is not None else profile("ideal")
        self.stats = BusStats()
        self._lock = threading.Lock()  # every change to `stats` (off-loop receivers count too)
        self.link_stats = LinkStats(keep_samples=keep_link_samples)
        self._ms_per_ns = 1e-6 * self.link.time_scale
        self._seq = itertools.count()  # next() is atomic: off-loop handlers may send
        # (class, addressee) -> publisher, family, key
        self._routes: dict[tuple[type, int | None], tuple[Any, str, str]] = {}
        self._subs: list[Subscription] = []
        self._kept: dict[type, bytes] = {}  # the last frame of each kind published with keep
        self._tasks: set[asyncio.Task] = set()
        self._closed = False
        self._shaped = not self.link.is_ideal
        if self._auth is not None and self._shaped:  # a fragment and its auth block fit
            from qswarm_net.transport._auth import require_room

            require_room(self.link.name, self.link.max_payload_bytes)
        self._tx = None
        self.remote_radio = False
        """Whether the swarm's channel service models this node's radio queue (a shared
        channel): frames are best handed over as they come, since the service queues them
        in modelled time; waiting for each one's answer would space them by its lag."""
        channel = self._commons.channel
        if self._shaped and medium is None and channel is not None:
            if channel.profile != self.link:
                raise TransportError(f"node {node_id} is on link {self.link.name!r}, the "
                                     f"session's shared channel on {channel.profile.name!r}")
            self.medium = None
            self._tx = channel.transmitter(node_id, self.link_stats)
            self.remote_radio = True
        elif self._shaped:
            self.medium = medium if medium is not None else self._commons.medium_for(self.link)
            self._tx = TxShaper(self.link, self.medium, node_id=node_id, stats=self.link_stats,
                                slack=self._commons.timer_slack())
        else:
            self.medium = medium
        self._short = self._auth is not None and _short_tags(self.link)
        self._token = None
        if announce:
            self.announce()

    # -- state ----------------------------------------------------------------------------

    @property
    def session(self) -> BusHost:
        """The session this node is on (a `SwarmSession`)."""
        return self._session

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError(f"the bus of node {self.node_id} is closed")

    def announce(self) -> None:
        """Declare the node's liveliness token (idempotent; nothing for role None).

        A node that must subscribe before others may count on it (an agent that has to
        hear MissionStart) opens its bus with `announce=False` and calls this when ready.
        """
        self._check_open()
        if self._token is not None or self.role is None:
            return
        if self.role == "robot":
            key = keys.alive_robot_key(self.swarm, self.node_id)
        else:
            key = keys.alive_coordinator_key(self.swarm)
        self._token = self._session.declare_token(key)

    @property
    def announced(self) -> bool:
        return self._token is not None

    def withdraw(self) -> None:
        """Undeclare the node's liveliness token (idempotent): the node has left the swarm,
        though its bus stays open for what it still has to say."""
        if self._token is not None and not self._session.closed:
            self._token.undeclare()
        self._token = None

    def count_drop(self, cause: str) -> None:
        """Count one message lost on its way to this node's code, by cause."""
        with self._lock:
            self.stats.dropped[cause] += 1

    def count_delivered(self, family: str, count: int) -> None:
        """Count `count` more deliveries of `family` (thread safe): a receiver that
        serves several nodes counts one delivery a node, as their own subscriptions would."""
        with self._lock:
            self.stats.delivered[family] += count

    def _new_rx(self) -> RxShaper | None:
        if not self._shaped:
            return None
        from qswarm_net.links import RxShaper
        from qswarm_net.transport._auth import MAX_BLOCK_BYTES

        return RxShaper(self.link, node_id=self.node_id, stats=self.link_stats,
                        slack=self._commons.timer_slack(),
                        max_sources=self._commons.trust.max_sources,
                        reserve=0 if self._auth is None else MAX_BLOCK_BYTES)

    def _track(self, awaitable: Any) -> None:
        task = asyncio.ensure_future(awaitable)
        self._tasks.add(task)
        task.add_done_callback(self._task_done)

    def _task_done(self, task: asyncio.Task) -> None:
        self._tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            with self._lock:
                self.stats.rejected["handler_error"] += 1
            log.error("async handler failed", exc_info=task.exception())

    # -- publish --------------------------------------------------------------------------

    @property
    def authenticated(self) -> bool:
        """Whether this node's samples are tagged and its receivers check tags (a secure
        swarm: docs/security.md)."""
        return self._auth is not None

    def prepare(self, *kinds: type) -> None:
        """Make this node's senders of the message classes `kinds` now (on their family's
        key, to nobody in particular), so that the first of each costs no declaration: a
        host of many robots declares them before its mission, not in its first rounds."""
        for kind in kinds:
            self._route(kind, None)

    def _route(self, kind: type, to: int | None) -> tuple[Any, str, str]:
        """(the Zenoh sender, family name, key) of messages of `kind` to `to` (cached)."""
        route = self._routes.get((kind, to))
        if route is None:
            if self._closed:
                raise TransportError(f"the bus of node {self.node_id} is closed")
            family = kind.FAMILY
            key = keys.key_for(kind, self.swarm, self.node_id, to)
            route = self._routes[(kind, to)] = (
                self._session.publisher(key, family), family.value, key)
        return route

    def _frame(self, message: Any, to: int | None) -> tuple[Any, str, bytes]:
        """Encode `message` for this node: its Zenoh publisher, key and the frame."""
        if self._closed:
            raise TransportError(f"the bus of node {self.node_id} is closed")
        route = self._routes.get((type(message), to)) or self._route(type(message), to)
        seq = next(self._seq) & 0xFFFFFFFF  # the wire carries seq as uint32
        frame = encode(message, self.node_id, seq, time.time_ns())
        with self._lock:
            self.stats.sent[route[1]] += 1
            if self._tx is None:  # no shaper counts them on the ideal link: this does
                self.link_stats.frames_sent += 1
                self.link_stats.bytes_sent += len(frame)
        return route[0], route[2], frame

    async def publish(self, message: Any, *, to: int | None = None, keep: bool = False) -> bool:
        """Send `message` on its family's key (`to`: the robot of a coordinator update,
        None for the broadcast), waiting for the link to carry it. Returns False when the
        link dropped it (counted). With `keep`, the frame is kept, byte for byte, as the
        last of its kind (`kept`), for whoever asks later.

        Raises TransportError if the bus is closed, ProtocolError if the message is invalid.
        """
        pub, key, frame = self._frame(message, to)
        if keep:
            self._kept[type(message)] = frame
        if self._tx is None:
            self._put_now(pub, key, frame)
            return True
        return await self._tx.send(frame, lambda payload, att: self._put(pub, key, payload, att),
                                   extra_bytes=self._block_bytes(key))

    def send(self, message: Any, *, to: int | None = None) -> None:
        """`publish` without waiting, for synchronous handlers: on the `ideal` link the
        frame is on Zenoh when this returns; on a shaped link it joins the node's radio
        queue (a task owned by the bus).

        Safe to call from an off-loop handler on the `ideal` link (nothing else there
        touches the loop).

        Raises TransportError if the bus is closed, ProtocolError if the message is invalid.
        """
        pub, key, frame = self._frame(message, to)
        if self._tx is None:
            self._put_now(pub, key, frame)
            return
        self._track(self._tx.send(frame, lambda payload, att: self._put(pub, key, payload, att),
                                  extra_bytes=self._block_bytes(key)))

    def _block_bytes(self, key: str) -> int:
        """The auth block each fragment on `key` carries (0 without frame tags): charged
        airtime by the link model (docs/links.md)."""
        auth = self._auth
        return 0 if auth is None else auth.block_bytes(key, short=self._short)

    def outgoing(self, message: Any) -> tuple[Any, bytes, bytes | None]:
        """`message` encoded (and tagged) for `put_frames`: (sender, frame, attachment),
        counted as sent. Only on the `ideal` link, where a frame goes straight to Zenoh.

        Raises TransportError if the bus is closed, ProtocolError if the message is invalid.
        """
        if self._tx is not None:
            raise TransportError("a shaped link sends through its radio: use send")
        pub, key, frame = self._frame(message, None)
        return pub, frame, self._tag(key, frame)

    def _tag(self, key: str, frame: bytes) -> bytes | None:
        """The attachment of a whole frame on `key`: its tag in a secure swarm, else None."""
        auth = self._auth
        return None if auth is None else auth.seal(self.node_id, key, frame, None,
                                                   short=self._short)

    def _put_now(self, pub: Any, key: str, frame: bytes) -> None:
        pub.put(frame, attachment=self._tag(key, frame))

    def _put(self, pub: Any, key: str, payload: bytes, attachment: bytes | None) -> None:
        if self._closed or self._session.closed:
            return
        if self._auth is not None:
            attachment = self._auth.seal(self.node_id, key, payload, attachment,
                                         short=self._short)
        pub.put(payload, attachment=attachment)

    # -- subscribe ------------------------------------------------------------------------

    def subscribe(
        self,
        keyexpr: str,
        handler: Handler,
        *,
        kinds: tuple[type, ...] | None = None,
        batched: bool = False,
        threadsafe: bool = False,
    ) -> Subscription:
        """Call `handler(envelope, key)` for every valid, fresh message on `keyexpr`
        (optionally only of the message classes `kinds`).

        By default the handler runs on the event loop, and an async handler's coroutine is
        run as a task owned by the bus. `batched` takes this key expression's samples from
        Zenoh in batches, on an intake thread of its own (for the few subscriptions that
        carry most of the traffic; see docs/transport.md). `threadsafe` declares a plain,
        thread-safe handler that needs no event loop: on the `ideal` link it then runs on
        the intake thread, which saves the hop into the loop; on a shaped link it runs on
        the loop like any other (the link's timers live there). Off the loop it may `send`,
        but must not touch asyncio objects or close subscriptions (use
        `loop.call_soon_threadsafe`).
        """
        sub = self._subscription(keyexpr, handler, kinds, threadsafe, None)
        self._session.add_receiver(keyexpr, sub, batched=batched)
        return sub

    def subscribe_keys(
        self,
        keyexprs: Sequence[str],
        handler: Handler,
        *,
        kinds: tuple[type, ...] | None = None,
        threadsafe: bool = False,
    ) -> Subscription:
        """`subscribe` on each of `keyexprs` (exact keys, e.g. the neighbours' keys of one
        family), with one subscription: one receiver on the link, one handler, one
        `close()`. A process then hears exactly those keys, where the family's wildcard
        would bring it the whole swarm's traffic of that family.
        """
        keyexprs = tuple(dict.fromkeys(keyexprs))
        if not keyexprs:
            raise TransportError("subscribe_keys needs at least one key")
        label = keyexprs[0] if len(keyexprs) == 1 else f"{keyexprs[0]} (+{len(keyexprs) - 1})"
        sub = self._subscription(label, handler, kinds, threadsafe, keyexprs)
        for key in keyexprs:
            self._session.add_receiver(key, sub)
        return sub

    def _subscription(self, keyexpr: str, handler: Handler, kinds: tuple[type, ...] | None,
                      threadsafe: bool, keyexprs: tuple[str, ...] | None) -> Subscription:
        self._check_open()
        if threadsafe and inspect.iscoroutinefunction(handler):
            raise TransportError("a threadsafe handler runs off the event loop: it cannot be "
                                 "async")
        codes = None if kinds is None else frozenset(cls.KIND for cls in kinds)
        sub = Subscription(
            keyexpr, handler, codes, stats=self.stats, lock=self._lock, commons=self._commons,
            ms_per_ns=self._ms_per_ns, rx=self._new_rx(), spawn=self._track,
            release=self._remove, off_loop=threadsafe, keys=keyexprs,
        )
        self._subs.append(sub)
        return sub

    def listen(
        self, keyexpr: str, *, maxsize: int = 4096, kinds: tuple[type, ...] | None = None
    ) -> Listener:
        """An async iterator over the messages on `keyexpr` (see `Listener`)."""
        return Listener(self, keyexpr, maxsize, kinds)

    def _remove(self, sub: Subscription) -> None:
        if sub in self._subs:
            self._subs.remove(sub)
            for key in sub.keys:
                self._session.remove_receiver(key, sub)
            sub.detach()

    # -- presence and queries --------------------------------------------------------------

    def members(self) -> frozenset[int]:
        """The ids of the robots whose liveliness tokens are alive now."""
        return self._session.membership.robots()

    def watch_members(self, callback: Callable[[MembershipEvent], None]) -> Callable[[], None]:
        """Call `callback(event)` on every join and leave; returns a function that stops it."""
        return self._session.membership.watch(callback)

    async def wait_members(self, count: int, *, timeout: float, stall: bool = False
                           ) -> frozenset[int]:
        """Wait until at least `count` robots are alive; raises TimeoutError after
        `timeout` s, or with `stall` once no robot has joined for `timeout` s."""
        membership = self._session.membership
        if stall:
            await membership.wait_joining(count, timeout)
        else:
            await membership.wait_for(lambda m: m.robot_count >= count, timeout)
        return membership.robots()

    def equivocations(self) -> frozenset[int]:
        """The signers whose keys this session saw in two hands (`auth_equivocation`;
        empty without frame tags)."""
        auth = self._auth
        return frozenset() if auth is None else frozenset(auth.equivocations)

    def revoked(self) -> frozenset[int]:
        """The node ids on the secure swarm's deny list now (empty without frame tags)."""
        auth = self._auth
        return frozenset() if auth is None else auth.denied(now=True)

    def kept(self, kind: type) -> bytes | None:
        """The last frame of message class `kind` published with `keep` (None if none);
        safe to call from any thread."""
        return self._kept.get(kind)

    def declare_queryable(self, key: str, provide: Callable[[], bytes | None]) -> Any:
        """Answer queries on `key` with `provide()` (called on a Zenoh thread; None: no
        reply)."""
        self._check_open()
        return self._session.declare_queryable(key, provide)

    async def query(self, selector: str, *, timeout: float = 2.0) -> list[bytes]:
        """The reply payloads to a query on `selector`."""
        self._check_open()
        return await self._session.get(selector, timeout=timeout)

    # -- teardown -------------------------------------------------------------------------

    def snapshot(self) -> BusStats:
        """The bus counters with the link's drop causes merged into `dropped`."""
        stats = BusStats.merged([self.stats])
        for cause, count in self.link_stats.drops.items():
            if count:
                stats.dropped[cause] += count
        return stats

    async def aclose(self) -> None:
        """Withdraw the liveliness token, stop every subscription and handler task.

        Idempotent. Closing without any goodbye message is also how a crash looks.
        """
        if self._closed:
            return
        self._closed = True
        self.withdraw()
        for sub in list(self._subs):
            self._remove(sub)
        if self._tx is not None:
            self._tx.close()
        tasks = list(self._tasks)
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.gather(*tasks, return_exceptions=True)
        self._session.forget_bus(self)


def put_frames(frames: Sequence[tuple[Any, bytes, bytes | None]]) -> None:
    """Put the frames of `Bus.outgoing` on Zenoh back to back, then hand them to their
    session's own receivers. One frame at a time, each put wakes Zenoh's sending thread
    and leaves in a TCP write of its own; back to back, Zenoh batches them, and the router
    and the receivers read a batch where they would read every frame."""
    for pub, frame, attachment in frames:
        (pub.put_zenoh if type(pub) is LocalPut else pub.put)(frame, attachment=attachment)
    for pub, frame, attachment in frames:
        if type(pub) is LocalPut:
            pub.put_here(frame, attachment=attachment)
