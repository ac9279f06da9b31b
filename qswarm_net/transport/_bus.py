"""A node's bus: typed publish and subscribe through its radio link, presence, counters."""

from __future__ import annotations

import asyncio
import inspect
import logging
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from protocol import Envelope, ProtocolError, encode, keys
from qswarm_net.errors import TransportError
from qswarm_net.transport._freshness import FrameOrder
from qswarm_net.transport._membership import MembershipEvent
from qswarm_net.transport._stats import BusStats

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, Medium
    from qswarm_net.transport._session import SwarmSession

log = logging.getLogger("qswarm_net.transport")

Handler = Callable[[Envelope, str], Any]


class Subscription:
    """One handler on one key expression of one node; `close()` stops it.

    Each subscription is its own receiver on the link: loss, latency and reassembly are
    decided for it alone, and it rejects malformed and stale frames on its own. Stale
    means not newer, by (stamp_ns, seq), than the last frame of the same kind from the same
    sender on the same key: a replay, or a frame overtaken by a newer one of its kind
    (link jitter may reorder frames; one kind never vetoes another). `FrameOrder` also
    refuses stamps beyond the session's freshness window and senders their key does not
    name, and bounds what it remembers.
    """

    __slots__ = ("_bus", "_handler", "_order", "_rx", "keyexpr", "kinds")

    def __init__(self, bus: Bus, keyexpr: str, handler: Handler, kinds: frozenset[int] | None):
        self._bus = bus
        self.keyexpr = keyexpr
        self._handler = handler
        self.kinds = kinds
        cfg = bus._session.config
        self._order = FrameOrder(ahead_s=cfg.stamp_ahead_s, max_age_s=cfg.stamp_max_age_s,
                                 capacity=cfg.max_sources)
        self._rx = bus._new_rx()

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        """A sample reached this receiver over Zenoh (on the loop thread)."""
        if self._rx is None:
            self._on_frame(key, payload)
            return
        try:
            self._rx.receive(key, payload, attachment, lambda frame: self._on_frame(key, frame))
        except ProtocolError as err:  # a fragment header that is not one
            self._bus.stats.rejected["malformed"] += 1
            self._bus._session.note_malformed(key, err)

    def _on_frame(self, key: str, frame: bytes) -> None:
        bus = self._bus
        if bus._closed:
            return
        stats = bus.stats
        try:
            env = bus._session.decode_frame(frame)
        except ProtocolError as err:
            stats.rejected["malformed"] += 1
            bus._session.note_malformed(key, err)
            return
        if self.kinds is not None and env.kind not in self.kinds:
            return
        now_ns = time.time_ns()
        refused = self._order.admit(key, env.sender, env.kind, env.stamp_ns, env.seq, now_ns)
        if refused is not None:
            stats.rejected[refused] += 1
            return
        families = bus._session.family_of_kind
        family = families.get(env.kind)
        if family is None:
            family = families[env.kind] = env.message.FAMILY.value
        stats.delivered[family] += 1
        stats.record_latency(family, (now_ns - env.stamp_ns) * bus._ms_per_ns)
        try:
            result = self._handler(env, key)
        except Exception:
            stats.rejected["handler_error"] += 1
            log.exception("handler for %s failed on a %s", self.keyexpr, type(env.message).__name__)
            return
        if result is not None and inspect.isawaitable(result):
            bus._track(result)

    def close(self) -> None:
        """Stop delivering to this handler."""
        self._bus._remove(self)


class Listener:
    """`async for env, key in bus.listen(keyexpr):` — a subscription read as an iterator.

    It holds at most `maxsize` undelivered messages; beyond that it drops the newest and
    counts `dropped["listener_full"]`.
    """

    def __init__(self, bus: Bus, keyexpr: str, maxsize: int, kinds: frozenset[int] | None):
        self._queue: asyncio.Queue[tuple[Envelope, str]] = asyncio.Queue(maxsize)
        self._bus = bus
        self._sub = bus.subscribe(keyexpr, self._put, kinds=kinds)

    def _put(self, env: Envelope, key: str) -> None:
        try:
            self._queue.put_nowait((env, key))
        except asyncio.QueueFull:
            self._bus.stats.dropped["listener_full"] += 1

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
    latency, reassembly) after Zenoh. On the `ideal` link both are skipped.
    """

    def __init__(
        self,
        session: SwarmSession,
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
        self.node_id = node_id
        self.swarm = session.swarm
        self.role = role
        self.link = link if link is not None else profile("ideal")
        self.stats = BusStats()
        self.link_stats = LinkStats(keep_samples=keep_link_samples)
        self._ms_per_ns = 1e-6 * self.link.time_scale
        self._seq = 0
        self._subs: list[Subscription] = []
        self._tasks: set[asyncio.Task] = set()
        self._closed = False
        self._shaped = not self.link.is_ideal
        self._tx = None
        if self._shaped:
            from qswarm_net.links import TimerSlack

            if session.timer_slack is None:
                session.timer_slack = TimerSlack()
            self.medium = medium if medium is not None else session.medium_for(self.link)
            self._tx = TxShaper(self.link, self.medium, node_id=node_id, stats=self.link_stats,
                                slack=session.timer_slack)
        else:
            self.medium = medium
        self._token = None
        if announce:
            self.announce()

    # -- state ----------------------------------------------------------------------------

    @property
    def session(self) -> SwarmSession:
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

    def _new_rx(self) -> Any:
        if not self._shaped:
            return None
        from qswarm_net.links import RxShaper

        return RxShaper(self.link, node_id=self.node_id, stats=self.link_stats,
                        slack=self._session.timer_slack,
                        max_sources=self._session.config.max_sources)

    def _track(self, awaitable: Any) -> None:
        task = asyncio.ensure_future(awaitable)
        self._tasks.add(task)
        task.add_done_callback(self._task_done)

    def _task_done(self, task: asyncio.Task) -> None:
        self._tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            self.stats.rejected["handler_error"] += 1
            log.error("async handler failed", exc_info=task.exception())

    # -- publish --------------------------------------------------------------------------

    def _frame(self, message: Any, to: int | None) -> tuple[Any, bytes]:
        """Encode `message` for this node: its Zenoh publisher and the frame."""
        if self._closed:
            raise TransportError(f"the bus of node {self.node_id} is closed")
        key = keys.key_for(message, self.swarm, self.node_id, to)
        seq = self._seq
        self._seq = (seq + 1) & 0xFFFFFFFF  # the wire carries seq as uint32
        frame = encode(message, self.node_id, seq, time.time_ns())
        family = message.FAMILY
        self.stats.sent[family.value] += 1
        return self._session.publisher(key, family), frame

    async def publish(self, message: Any, *, to: int | None = None) -> bool:
        """Send `message` on its family's key (`to`: the robot of a coordinator update,
        None for the broadcast), waiting for the link to carry it. Returns False when the
        link dropped it (counted).

        Raises TransportError if the bus is closed, ProtocolError if the message is invalid.
        """
        pub, frame = self._frame(message, to)
        if self._tx is None:
            pub.put(frame)
            return True
        return await self._tx.send(frame, lambda payload, att: self._put(pub, payload, att))

    def send(self, message: Any, *, to: int | None = None) -> None:
        """`publish` without waiting, for synchronous handlers: on the `ideal` link the
        frame is on Zenoh when this returns; on a shaped link it joins the node's radio
        queue (a task owned by the bus).

        Raises TransportError if the bus is closed, ProtocolError if the message is invalid.
        """
        pub, frame = self._frame(message, to)
        if self._tx is None:
            pub.put(frame)
            return
        self._track(self._tx.send(frame, lambda payload, att: self._put(pub, payload, att)))

    def _put(self, pub: Any, payload: bytes, attachment: bytes | None) -> None:
        if self._closed or self._session.closed:
            return
        pub.put(payload, attachment=attachment)

    # -- subscribe ------------------------------------------------------------------------

    def subscribe(
        self, keyexpr: str, handler: Handler, *, kinds: tuple[type, ...] | None = None
    ) -> Subscription:
        """Call `handler(envelope, key)` on the loop for every valid, fresh message on
        `keyexpr` (optionally only of the message classes `kinds`). An async handler's
        coroutine is run as a task owned by the bus."""
        self._check_open()
        codes = None if kinds is None else frozenset(cls.KIND for cls in kinds)
        sub = Subscription(self, keyexpr, handler, codes)
        self._subs.append(sub)
        self._session.add_receiver(keyexpr, sub)
        return sub

    def listen(
        self, keyexpr: str, *, maxsize: int = 4096, kinds: tuple[type, ...] | None = None
    ) -> Listener:
        """An async iterator over the messages on `keyexpr` (see `Listener`)."""
        return Listener(self, keyexpr, maxsize, None if kinds is None else kinds)

    def _remove(self, sub: Subscription) -> None:
        if sub in self._subs:
            self._subs.remove(sub)
            self._session.remove_receiver(sub.keyexpr, sub)
            if sub._rx is not None:
                sub._rx.close()

    # -- presence and queries --------------------------------------------------------------

    def members(self) -> frozenset[int]:
        """The ids of the robots whose liveliness tokens are alive now."""
        return self._session.membership.robots()

    def watch_members(self, callback: Callable[[MembershipEvent], None]) -> Callable[[], None]:
        """Call `callback(event)` on every join and leave; returns a function that stops it."""
        return self._session.membership.watch(callback)

    async def wait_members(self, count: int, *, timeout: float) -> frozenset[int]:
        """Wait until at least `count` robots are alive; raises TimeoutError."""
        membership = self._session.membership
        await membership.wait_for(lambda m: len(m.robots()) >= count, timeout)
        return membership.robots()

    def declare_queryable(self, key: str, provide: Callable[[], bytes]) -> Any:
        """Answer queries on `key` with `provide()` (called on a Zenoh thread)."""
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
        if self._token is not None and not self._session.closed:
            self._token.undeclare()
        self._token = None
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
