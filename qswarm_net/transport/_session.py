"""One Zenoh session, bridged into asyncio, shared by the nodes (buses) of one process."""

from __future__ import annotations

import asyncio
import logging
import secrets
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING, Any

from protocol import Family, ProtocolError, keys
from qswarm_net.errors import TransportError
from qswarm_net.transport._auth import NONCE_BYTES
from qswarm_net.transport._bridge import ThreadBridge
from qswarm_net.transport._bus import Bus
from qswarm_net.transport._bus_host import SessionCommons
from qswarm_net.transport._config import SessionConfig
from qswarm_net.transport._freshness import Freshness
from qswarm_net.transport._inflight import CountedPut, LocalDeliveries, counts_deliveries
from qswarm_net.transport._intake import Fanout, KeyGroup, LocalPut, group_of
from qswarm_net.transport._membership import Membership
from qswarm_net.transport._qos import FAMILY_QOS, RAW_QOS, FamilyQos

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, Medium

log = logging.getLogger("qswarm_net.transport")

PUBLISHER_LIMIT = 256
"""Most Zenoh publishers a peer session declares; later keys are sent with `Session.put`.
With zenoh 1.x each declaration costs more the more publishers there are (20 000
publishers took 26 s to declare, 2.8 ms for the last ones), while a `Session.put` on the
key (`KeyPut`) costs a few microseconds more than a publisher's put, whatever the count.
A peer knows its peers' subscribers, so its puts go only where someone listens either way."""
CLIENT_PUBLISHER_LIMIT = 8192
"""Most Zenoh publishers a client session (an agents process of `launch`) declares for the
keys of the families every robot sends every round (`FamilyQos.per_round`: reports and
intents). A client's `Session.put` always crosses to the router, which finds the route of
each one anew (about 40 us of the router's CPU a frame here, against 5 us for a declared
publisher's) and drops it there when nobody subscribes, as nobody beyond its process does
for most intents; a declared publisher's route is kept, and its put reaches the router
only when someone subscribes (bench/bench_swarm.py, docs/performance.md). Declaring is the
price: 2 500 publishers took 0.4 s on this machine, 5 000 took 1.8 s."""


class KeyPut:
    """Sends on one key without a declared Zenoh publisher: `Session.put` on the key with
    the family's QoS (the `put`/`undeclare` of a publisher). The key stays a `str`: a
    `zenoh.KeyExpr` kept for it would save 0.2 us a put and cost about 500 bytes a key."""

    __slots__ = ("_key", "_options", "_z")

    def __init__(self, zsession: Any, key: str, options: dict) -> None:
        self._z = zsession
        self._key = key
        self._options = options

    def put(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        self._z.put(self._key, payload, attachment=attachment, **self._options)

    def undeclare(self) -> None:
        """Nothing was declared."""


class SwarmSession:
    """A Zenoh session for one swarm, with its samples delivered on the event loop.

    Nodes of this process (`Bus` objects, one per robot or coordinator) share it: each
    distinct key expression has one Zenoh subscriber here, which fans samples out to the
    local receivers. Use `open_session` rather than building one directly.
    """

    def __init__(self, config: SessionConfig, zsession: Any, loop: asyncio.AbstractEventLoop):
        self.config = config
        self.swarm = keys.validate_swarm(config.swarm)
        self._z = zsession
        self._loop = loop
        self._bridge = ThreadBridge(loop, self._dispatch, capacity=config.queue_capacity)
        self._fanouts: dict[str, Fanout] = {}
        self._groups: dict[str, KeyGroup] = {}  # family wildcard -> its exact keys' fan-outs
        self._hosted: dict[int, int] = {}  # node id -> open buses of it on this session
        self._publishers: dict[str, Any] = {}
        self._declared = 0  # of `_publishers`, the Zenoh publishers (the others: KeyPut)
        self._buses: set[Bus] = set()
        self._queryables: list[Any] = []
        self._commons = SessionCommons(Freshness(config.stamp_ahead_s, config.stamp_max_age_s,
                                           config.max_sources), auth=config.auth)
        self._membership: Membership | None = None
        self._closed = False
        self._closing = False  # closing its buses: the keys they leave need no subscriber
        self._liveliness_sub: Any = None
        self._coordinator_sub: Any = None
        self._local: LocalDeliveries | None = (
            LocalDeliveries(loop) if counts_deliveries(loop) else None)
        """On a model-clock loop: the frames on their way to this session's subscribers."""
        self._arrived = None if self._local is None else self._local.arrived

    @property
    def membership(self) -> Membership:
        """Who is alive in the swarm (robots, coordinator), from liveliness tokens.

        The liveliness subscription is declared on first use: a session whose nodes never
        ask (an agent on its own session) does not receive every join and leave of the
        swarm, which would cost N^2 events for N such sessions.
        """
        if self._liveliness_sub is None:
            self._liveliness_sub = self._watch_alive(keys.alive_pattern(self.swarm))
        return self._presence()

    @property
    def coordinator_alive(self) -> bool:
        """Whether the swarm's coordinator token is alive, watching that one token alone.

        Unlike `membership` this hears none of the robots' joins and leaves: a process of
        many robots that only needs to know whether its coordinator is there would receive
        every token of the swarm (N events for each of K processes, and the router's work
        of forwarding them) before the mission could start.
        """
        if self._liveliness_sub is None and self._coordinator_sub is None:
            self._coordinator_sub = self._watch_alive(keys.alive_coordinator_key(self.swarm))
        return self._presence().coordinator_alive

    async def wait_coordinator(self, *, alive: bool = True, timeout: float) -> None:
        """Wait until the coordinator's token is alive (or, `alive` False, gone), watching
        that one token as `coordinator_alive` does; raises TimeoutError after `timeout` s."""
        if self.coordinator_alive is alive:
            return
        await self._presence().wait_for(lambda m: m.coordinator_alive is alive, timeout)

    def _presence(self) -> Membership:
        if self._membership is None:
            self._check_open()
            self._membership = Membership()
        return self._membership

    def _watch_alive(self, keyexpr: str) -> Any:
        self._presence()
        return self._z.liveliness().declare_subscriber(
            keyexpr,
            self._zenoh_callback(lambda sample: ("alive", str(sample.key_expr), sample.kind)),
            history=True,
        )

    # -- plumbing -------------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def bridge_dropped(self) -> int:
        """Samples dropped because the event loop fell `queue_capacity` samples behind."""
        return self._bridge.dropped

    @property
    def commons(self) -> SessionCommons:
        """What the buses of this session share (decoder memo, timer slack, media)."""
        return self._commons

    @property
    def zenoh(self) -> Any:
        """The underlying `zenoh.Session` (for users' own Zenoh entities)."""
        return self._z

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError("the session is closed")

    def _zenoh_callback(self, convert: Callable[[Any], Any]) -> Any:
        """A Zenoh handler that runs `convert` on Zenoh's thread and pushes the result."""
        import zenoh

        push = self._bridge.push

        def on_sample(sample: Any) -> None:
            try:
                push(convert(sample))
            except Exception:  # never let an exception unwind into Zenoh's thread
                log.exception("dropping a sample that could not be read")

        return zenoh.handlers.Callback(on_sample, indirect=False)

    def _dispatch(self, item: tuple) -> None:
        """Runs on the loop thread for every sample that crossed the bridge."""
        try:
            if item[0] == "alive":
                self._on_alive(item[1], item[2])
            else:
                item[0].deliver(item)
        except Exception:
            log.exception("a receiver failed on a sample of %s", item[1])  # the key, either way

    def _on_alive(self, key: str, kind: Any) -> None:
        import zenoh

        try:
            parsed = keys.parse_key(key)
        except ProtocolError:
            return
        joined = kind == zenoh.SampleKind.PUT
        if parsed.family != "alive" or parsed.node is None:
            return
        role = "coordinator" if key.endswith("/coordinator") else "robot"
        self._presence().update(role, parsed.node, joined)

    # -- entities used by buses ------------------------------------------------------------

    def add_receiver(self, keyexpr: str, receiver: Any, *, batched: bool = False) -> None:
        """Feed `receiver.on_payload(key, payload, attachment)` with samples on `keyexpr`:
        on the event loop, or on the intake thread if `receiver.off_loop` is true.

        `batched` asks for the batched intake (see `_intake`) when this is the first
        receiver of `keyexpr`; later receivers share the intake the first one chose.
        Without it, an exact key of one sender or addressee (`.../<family>/<id>`) is
        served by its family's `KeyGroup` when the config groups subscriptions
        (`SessionConfig.group_subscriptions`, the default): frames this session puts on it
        come straight from the put, and Zenoh brings those of other sessions through a few
        subscribers, so that declaring stays cheap however many robots a process hosts.
        """
        self._check_open()
        fanout = self._fanouts.get(keyexpr)
        if fanout is None:
            wildcard = (None if batched or not self.config.group_subscriptions
                        else group_of(keyexpr))
            if wildcard is not None:
                group = self._group(wildcard)
                child, new = group.child(keyexpr, self._bridge.push_many)
                child.add(receiver)
                if new and not self._sent_here(group, keyexpr):
                    group.cover(keyexpr, self._z)
                return
            fanout = Fanout(keyexpr, self._bridge.push_many, batched=batched,
                            arrived=self._arrived)
            fanout.declare(self._z)
            self._fanouts[keyexpr] = fanout
            if self._local is not None:
                self._local.subscribed(keyexpr)
        fanout.add(receiver)

    def _group(self, wildcard: str) -> KeyGroup:
        group = self._groups.get(wildcard)
        if group is None:
            sender_keyed = keys.parse_key(wildcard[:-1] + "0").family != Family.UPDATE.value
            group = self._groups[wildcard] = KeyGroup(wildcard, sender_keyed=sender_keyed)
        return group

    def _sent_here(self, group: KeyGroup, key: str) -> bool:
        """Whether `key`'s frames come from a node of this session only (its sender's)."""
        return group.sender_keyed and int(key[len(group.prefix):]) in self._hosted

    def _hosting(self, node_id: int, delta: int) -> None:
        """A bus of `node_id` opened (+1) or closed (-1): the keys it sends on need no
        Zenoh subscriber here while it is open (its frames come from its puts)."""
        count = self._hosted.get(node_id, 0) + delta
        if count > 0:
            self._hosted[node_id] = count
        else:
            self._hosted.pop(node_id, None)
        if (count > 0) is (count - delta > 0) or self._closing:
            return
        for group in self._groups.values():
            key = f"{group.prefix}{node_id}"
            if not group.sender_keyed or key not in group.children:
                continue
            if count > 0:
                group.uncover(key)
            else:
                group.cover(key, self._z)

    def intake_counts(self) -> dict[str, int]:
        """Frames the key groups handed to this session's receivers: `local` from this
        session's own puts (no Zenoh round trip), `remote` through Zenoh, `unheard` from
        Zenoh on keys nobody here listens to (dropped); and `subscribers`, the Zenoh
        subscribers the groups hold."""
        groups = self._groups.values()
        return {"local": sum(g.local for g in groups), "remote": sum(g.remote for g in groups),
                "unheard": sum(g.unheard for g in groups),
                "subscribers": sum(g.declared for g in groups)}

    def remove_receiver(self, keyexpr: str, receiver: Any) -> None:
        fanout = self._fanouts.get(keyexpr)
        if fanout is not None:
            if fanout.remove(receiver) and fanout.empty:
                del self._fanouts[keyexpr]
                if self._local is not None:
                    self._local.unsubscribed(keyexpr)
                if not self._closed:
                    fanout.undeclare()
            return
        wildcard = group_of(keyexpr)
        group = None if wildcard is None else self._groups.get(wildcard)
        child = None if group is None else group.children.get(keyexpr)
        if child is None or not child.remove(receiver) or not child.empty:
            return
        del group.children[keyexpr]
        if self._closed:
            return
        group.uncover(keyexpr)
        if not group.children:
            del self._groups[wildcard]
            group.close()

    def publisher(self, key: str, family: Family | None) -> Any:
        """The (cached) sender of frames on `key`, with its family's QoS: a Zenoh publisher
        while fewer than `PUBLISHER_LIMIT` are declared (`CLIENT_PUBLISHER_LIMIT` for a
        family sent every round, in a client session), then a `KeyPut`."""
        pub = self._publishers.get(key)
        if pub is None:
            self._check_open()
            qos: FamilyQos = FAMILY_QOS.get(family, RAW_QOS) if family is not None else RAW_QOS
            limit = (CLIENT_PUBLISHER_LIMIT if qos.per_round and self.config.mode == "client"
                     else PUBLISHER_LIMIT)
            if self._declared < limit:
                pub = self._z.declare_publisher(key, **qos.publisher_options())
                self._declared += 1
            else:
                pub = KeyPut(self._z, key, qos.publisher_options())
            if self._local is not None:
                pub = CountedPut(pub, key, self._local)
            wildcard = group_of(key) if self.config.group_subscriptions else None
            if wildcard is not None:  # this session's receivers of the key get it from here
                pub = LocalPut(pub, key, wildcard, self._groups)
            self._publishers[key] = pub
        return pub

    def medium_for(self, profile: LinkProfile) -> Medium:
        """The radio medium every node on `profile` in this session shares."""
        return self._commons.medium_for(profile)

    def put_raw(self, key: str, payload: bytes, *, attachment: bytes | None = None) -> None:
        """Put raw bytes on `key`, bypassing codec and link (injection, replay)."""
        self._check_open()
        self.publisher(key, None).put(payload, attachment=attachment)

    def declare_token(self, key: str) -> Any:
        self._check_open()
        return self._z.liveliness().declare_token(key)

    def declare_queryable(self, key: str, provide: Callable[[], Any]) -> Any:
        """Answer queries on `key` with `provide()`: bytes, a list of (reply key, bytes) for
        several replies, or None (nothing to answer yet). It runs on a Zenoh thread, so it
        must only read an immutable snapshot (e.g. bytes prepared on the loop).

        In a secure swarm each reply is tagged by the node its key names, over the query's
        nonce (`FrameAuth.seal_reply`); a reply this process holds no key for goes
        untagged, and its querier refuses it."""
        import zenoh

        self._check_open()
        auth = self._commons.auth

        def on_query(query: Any) -> None:
            try:
                answer = provide()
                if answer is None:
                    return
                replies = [(key, answer)] if isinstance(answer, bytes) else answer
                nonce = b""
                if auth is not None and query.attachment is not None:
                    nonce = query.attachment.to_bytes()
                for reply_key, payload in replies:
                    attachment = None
                    if auth is not None:
                        try:
                            attachment = auth.seal_reply(reply_key, payload, nonce)
                        except KeyError:
                            attachment = None
                    query.reply(reply_key, payload, attachment=attachment)
            except Exception:
                log.exception("queryable %s failed", key)

        callback = zenoh.handlers.Callback(on_query, indirect=False)
        queryable = self._z.declare_queryable(key, callback)
        self._queryables.append(queryable)
        return queryable

    async def get(self, selector: str, *, timeout: float = 2.0) -> list[bytes]:
        """The payloads of every reply to a query on `selector` (empty if none in time).

        In a secure swarm the query carries a fresh random nonce and only replies tagged
        over it by the node their key names are kept; the others are counted by cause in
        `commons.rejected` and dropped. Replies are not consolidated then, so that a forged
        reply on a key cannot stand in for the genuine one."""
        return [payload for _, payload in await self.get_signed(selector, timeout=timeout)]

    async def get_signed(self, selector: str, *,
                         timeout: float = 2.0) -> list[tuple[int | None, bytes]]:
        """As `get`, each reply with the node whose key tagged it (a robot id, 0 for the
        coordinator, `CHANNEL_SIGNER`), or None in a swarm without frame tags: what a reply
        may speak for is bound to that node, not to what its payload says."""
        import zenoh

        self._check_open()
        done = self._loop.create_future()
        replies: list[tuple[int | None, bytes]] = []
        auth = self._commons.auth
        nonce = secrets.token_bytes(NONCE_BYTES) if auth is not None else None
        call_soon = self._loop.call_soon_threadsafe
        rejected = self._commons.rejected

        def on_reply(reply: Any) -> None:
            ok = reply.ok
            if ok is None:
                return
            payload = ok.payload.to_bytes()
            signer = None
            if auth is not None:
                attachment = ok.attachment
                verdict = auth.check_reply(str(ok.key_expr), payload,
                                           None if attachment is None else attachment.to_bytes(),
                                           nonce)
                if type(verdict) is str:
                    call_soon(rejected.update, (verdict,))
                    return
                signer = verdict
            call_soon(replies.append, (signer, payload))

        def on_done() -> None:
            call_soon(lambda: done.done() or done.set_result(None))

        options = {}
        if auth is not None:  # every reply, not Zenoh's latest one per key: a forged reply
            options["consolidation"] = zenoh.ConsolidationMode.NONE  # must not hide the real one
        self._z.get(selector, zenoh.handlers.Callback(on_reply, on_done, indirect=False),
                    timeout=timeout, attachment=nonce, **options)
        await asyncio.wait_for(done, timeout + 1.0)
        await asyncio.sleep(0)  # let replies scheduled before `done` land
        return replies

    # -- nodes ------------------------------------------------------------------------------

    def open_bus(
        self,
        node_id: int,
        *,
        link: LinkProfile | None = None,
        medium: Medium | None = None,
        role: str | None = "robot",
        keep_link_samples: int = 0,
        announce: bool = True,
    ) -> Bus:
        """A node's view of the swarm: publish, subscribe, presence, counters.

        `role` "robot" or "coordinator" declares the node's liveliness token; None declares
        none (an observer such as a recorder). `link` defaults to `ideal`; `medium`
        defaults to the one this session shares for that profile. `keep_link_samples` keeps
        that many raw applied delays in `bus.link_stats` (for tests and experiments).
        `announce` False leaves the token to `bus.announce()`, once the node is ready.
        """
        self._check_open()
        bus = Bus(
            self, node_id, link=link, medium=medium, role=role, keep_link_samples=keep_link_samples,
            announce=announce,
        )
        self._buses.add(bus)
        self._hosting(node_id, +1)
        return bus

    def forget_bus(self, bus: Bus) -> None:
        if bus in self._buses:
            self._buses.discard(bus)
            self._hosting(bus.node_id, -1)

    async def aclose(self) -> None:
        """Close every bus, undeclare everything, close the Zenoh session."""
        if self._closed:
            return
        self._closing = True
        if self._commons.channel is not None:
            self._commons.channel.close()  # frames waiting for the channel service end now
        for bus in list(self._buses):
            await bus.aclose()
        self._closed = True
        self._bridge.close()
        for fanout in self._fanouts.values():
            fanout.undeclare()
        self._fanouts.clear()
        for group in self._groups.values():
            group.close()
        self._groups.clear()
        for pub in self._publishers.values():
            try:
                pub.undeclare()
            except RuntimeError:  # an off-loop handler is putting on it right now:
                pass  # closing the Zenoh session below undeclares it all the same
        self._publishers.clear()
        for queryable in self._queryables:
            queryable.undeclare()
        self._queryables.clear()
        for sub in (self._liveliness_sub, self._coordinator_sub):
            if sub is not None:
                sub.undeclare()
        self._z.close()


@asynccontextmanager
async def open_session(config: SessionConfig | None = None) -> AsyncIterator[SwarmSession]:
    """`async with open_session(config) as session:` — a Zenoh session on the running loop.

    Raises TransportError if Zenoh cannot open the session (e.g. the port is taken).
    """
    import zenoh

    config = config or SessionConfig()
    loop = asyncio.get_running_loop()
    try:
        zsession = zenoh.open(config.to_zenoh())
    except zenoh.ZError as err:
        where = ", ".join(config.listen or config.connect) or "the configured endpoints"
        raise TransportError(f"cannot open a Zenoh session on {where}: {err}") from err
    session = SwarmSession(config, zsession, loop)
    try:
        yield session
    finally:
        await session.aclose()


@asynccontextmanager
async def open_bus(
    config: SessionConfig | SwarmSession | None = None,
    *,
    node_id: int,
    link: LinkProfile | None = None,
    medium: Medium | None = None,
    role: str | None = "robot",
) -> AsyncIterator[Bus]:
    """`async with open_bus(config, node_id=3) as bus:` — one node on its own session, or on
    a session given in place of the config (agents that share a process may share one)."""
    if isinstance(config, SwarmSession):
        bus = config.open_bus(node_id, link=link, medium=medium, role=role)
        try:
            yield bus
        finally:
            await bus.aclose()
        return
    async with open_session(config) as session:
        bus = session.open_bus(node_id, link=link, medium=medium, role=role)
        try:
            yield bus
        finally:
            await bus.aclose()
