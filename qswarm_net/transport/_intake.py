"""Where samples leave Zenoh: one subscriber per key expression, and its local receivers.

Two intakes, chosen per key expression when its first receiver arrives:
- callback (the default): Zenoh calls Python on its receiving thread for every sample.
  No thread of ours; but every sample takes the GIL on Zenoh's thread, which a busy stream
  pays for in contention with the event loop.
- batched: Zenoh puts samples into its own bounded FIFO channel without touching Python;
  one intake thread of ours waits on it and takes everything that has arrived in one go.
  A stream then costs the GIL once per batch, not once per sample (several times the
  throughput; a lone sample is no slower, though it wakes one more thread). One thread per
  batched key expression, so it is meant for the few subscriptions that carry most of the
  traffic (report intake, recorders), not for every key of every agent.

Either way a receiver marked `off_loop` is called right there, on the intake thread (it
must be thread-safe); the others get the sample on the event loop, through the session's
`ThreadBridge`, in batches.

Exact keys of one sender or addressee are kept per family in a `KeyGroup`: frames the
session puts on them reach their receivers from the put (`LocalPut`), and the group's few
Zenoh subscribers bring only other sessions' frames.
"""

from __future__ import annotations

import logging
import sys
import threading
from collections.abc import Callable
from typing import Any

from protocol import ProtocolError, keys

log = logging.getLogger("qswarm_net.transport")

CHANNEL_CAPACITY = 65_536
"""Samples Zenoh's FIFO channel of a batched intake holds (Zenoh's thread waits when full,
which is congestion control BLOCK end to end)."""
BATCH_LIMIT = 4096
"""Most samples one wake of a batched intake takes from its channel."""

Item = tuple  # (fanout, key, payload, attachment)


def sample_item(fanout: Fanout, sample: Any) -> Item:
    """What a receiver needs of a Zenoh sample, copied out (the sample is Zenoh's). On a
    key expression without wildcards the sample's key is the key expression itself, so it
    is not read again."""
    attachment = sample.attachment
    return (
        fanout,
        fanout.exact_key or str(sample.key_expr),
        sample.payload.to_bytes(),
        None if attachment is None else attachment.to_bytes(),
    )


class Fanout:
    """One Zenoh subscriber and the local receivers it feeds.

    A receiver has `on_payload(key, payload, attachment)`; with a true `off_loop`
    attribute it is called on the intake thread, otherwise on the event loop.

    Adding or removing a loop-side receiver is O(1): they are kept in an ordered dict, and
    the tuple that a delivery walks is rebuilt only on the first delivery after a change
    (a fan-out of 10 000 robots that all unsubscribe costs 10 000 steps, not 10^8).
    """

    __slots__ = ("_arrived", "_loop_set", "_loop_stale", "_off_loop", "_on_loop", "_push_many",
                 "_thread", "batched", "exact_key", "keyexpr", "subscriber")

    def __init__(self, keyexpr: str, push_many: Callable[[list[Item]], None], *,
                 batched: bool, arrived: Callable[[int], None] | None = None) -> None:
        self.keyexpr = keyexpr
        self._arrived = arrived  # told of each sample handed over (a model-clock loop)
        self.exact_key: str | None = None  # the canonical key, when keyexpr has no wildcard
        self.batched = batched
        self._push_many = push_many
        self._loop_set: dict[Any, None] = {}  # loop-side receivers, in the order they came
        self._on_loop: tuple[Any, ...] = ()  # their snapshot, which a delivery walks
        self._loop_stale = False
        self._off_loop: tuple[Any, ...] = ()
        self._thread: threading.Thread | None = None
        self.subscriber: Any = None

    # -- receivers (event loop) --------------------------------------------------------------

    @property
    def receivers(self) -> tuple[Any, ...]:
        return (*self._loop_set, *self._off_loop)

    @property
    def empty(self) -> bool:
        return not self._loop_set and not self._off_loop

    def add(self, receiver: Any) -> None:
        if getattr(receiver, "off_loop", False):
            # a tuple, replaced whole: the intake thread reads it without a lock
            self._off_loop = (*self._off_loop, receiver)
        else:
            self._loop_set[receiver] = None
            self._loop_stale = True

    def remove(self, receiver: Any) -> bool:
        """Forget `receiver`; False if it was not one of ours."""
        if receiver in self._loop_set:
            del self._loop_set[receiver]
            self._loop_stale = True
            return True
        if receiver in self._off_loop:
            self._off_loop = tuple(r for r in self._off_loop if r is not receiver)
            return True
        return False

    def deliver(self, item: Item) -> None:
        """Hand one sample to the loop-side receivers (on the event loop). A receiver that
        unsubscribes others meanwhile does not disturb the walk (a snapshot is walked; a
        removed receiver is inactive already)."""
        if self._loop_stale:
            self._on_loop = tuple(self._loop_set)
            self._loop_stale = False
        _, key, payload, attachment = item
        for receiver in self._on_loop:
            receiver.on_payload(key, payload, attachment)

    # -- Zenoh side --------------------------------------------------------------------------

    def declare(self, zsession: Any) -> None:
        """Declare the Zenoh subscriber (and the intake thread of a batched fanout)."""
        import zenoh

        canonical = str(zenoh.KeyExpr(self.keyexpr))
        if "*" not in canonical and "$" not in canonical:
            self.exact_key = canonical
        if not self.batched:
            self.subscriber = zsession.declare_subscriber(
                self.keyexpr, zenoh.handlers.Callback(self._on_sample, indirect=False))
            return
        self.subscriber = zsession.declare_subscriber(
            self.keyexpr, zenoh.handlers.FifoChannel(CHANNEL_CAPACITY))
        self._thread = threading.Thread(target=self._drain_channel, daemon=True,
                                        name=f"qswarm-intake {self.keyexpr}")
        self._thread.start()

    def undeclare(self) -> None:
        """Undeclare the subscriber; a batched intake's thread ends once its channel is
        closed (within Zenoh's 100 ms receive poll)."""
        if self.subscriber is not None:
            self.subscriber.undeclare()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=1.0)

    def _on_sample(self, sample: Any) -> None:
        """Zenoh's callback, on its receiving thread."""
        try:
            self._hand_over([sample_item(self, sample)])
        except Exception:  # never let an exception unwind into Zenoh's thread
            log.exception("dropping a sample on %s that could not be read", self.keyexpr)
        finally:
            if self._arrived is not None:
                self._arrived(1)

    def _drain_channel(self) -> None:
        """The intake thread of a batched fanout: wait for a sample, take all that came."""
        import zenoh

        channel = self.subscriber.handler  # not the subscriber: undeclare must not wait on recv
        recv, try_recv = channel.recv, channel.try_recv
        while True:
            try:
                sample = recv()  # releases the GIL while it waits
            except zenoh.ZError:  # the subscriber was undeclared: the channel is closed
                return
            try:
                batch = [sample_item(self, sample)]
                closed = False
                while len(batch) < BATCH_LIMIT:
                    try:
                        sample = try_recv()
                    except zenoh.ZError:  # closed meanwhile: deliver what came, then end
                        closed = True
                        break
                    if sample is None:
                        break
                    batch.append(sample_item(self, sample))
                self._hand_over(batch)
                if self._arrived is not None:
                    self._arrived(len(batch))
                if closed:
                    return
            except Exception:
                log.exception("dropping samples on %s that could not be read", self.keyexpr)

    def _hand_over(self, items: list[Item]) -> None:
        for receiver in self._off_loop:
            for _, key, payload, attachment in items:
                try:
                    receiver.on_payload(key, payload, attachment)
                except Exception:
                    log.exception("an off-loop receiver failed on a sample of %s", key)
        if self._loop_set:
            self._push_many(items)


EXACT_KEYS = 64
"""Most exact keys of one family a `KeyGroup` declares one Zenoh subscriber each for; past
that it declares the family's wildcard instead (one subscriber, and the family's traffic of
the whole swarm, dropped on Zenoh's thread where nobody here listens)."""


class KeyGroup:
    """The exact keys of one family (`.../<family>/<id>`) that this session's nodes listen
    to, one `Fanout` each, and the few Zenoh subscribers that bring them their frames from
    other sessions.

    Zenoh's cost to declare an entity grows with the entities already declared (with
    zenoh 1.x, some 0.07 ms more per 1 000 subscribers on each new one), so 10 000 robots
    that each declared their own update key and their neighbours' position and intent keys
    (30 000 keys) would spend minutes declaring. A group keeps the declarations few:

    - Frames put by this session reach the group's receivers straight from the put
      (`LocalPut`), never through Zenoh: the group's subscribers are declared for remote
      origins only (`zenoh.Locality.REMOTE`), and the keys whose sender is a node of this
      session (`sender_keyed` families: every family but the addressed updates) need no
      subscriber at all.
    - Every other key gets one subscriber of its own, as long as there are at most
      `EXACT_KEYS` of them: a process then receives exactly the frames its nodes listen to
      (a process hosting a neighbourhood of robots hears its few neighbours beyond it).
    - Past `EXACT_KEYS`, one subscriber on the family's wildcard (`qswarm/<s>/<family>/*`)
      replaces them, as long as the group has keys; a sample on a key nobody here listens
      to is then dropped on Zenoh's thread, before its payload is copied.

    A Zenoh sample finds its receivers with one dict look-up. `local`, `remote` and
    `unheard` count the frames handed over from this session's own puts, those from
    Zenoh, and those from Zenoh that nobody here listens to (dropped).
    """

    __slots__ = ("_exact", "_wide", "children", "keyexpr", "local", "prefix", "remote",
                 "sender_keyed", "unheard")

    def __init__(self, keyexpr: str, *, sender_keyed: bool) -> None:
        self.keyexpr = keyexpr  # the family's wildcard
        self.prefix = keyexpr[:-1]  # `qswarm/<s>/<family>/`
        self.sender_keyed = sender_keyed
        self.children: dict[str, Fanout] = {}  # exact key -> its receivers
        self._exact: dict[str, Any] = {}  # exact key -> its remote-only Zenoh subscriber
        self._wide: Any = None  # the remote-only subscriber on the wildcard, once declared
        self.local = 0
        self.remote = 0
        self.unheard = 0

    def child(self, key: str, push_many: Callable[[list[Item]], None]) -> tuple[Fanout, bool]:
        """The fan-out of the exact `key`, and whether it was made now (it declares
        nothing: `cover` does)."""
        fanout = self.children.get(key)
        if fanout is not None:
            return fanout, False
        fanout = Fanout(key, push_many, batched=False)
        fanout.exact_key = key
        self.children[key] = fanout
        return fanout, True

    @property
    def declared(self) -> int:
        """The Zenoh subscribers this group holds now."""
        return len(self._exact) + (self._wide is not None)

    @property
    def wide(self) -> bool:
        """Whether the family's wildcard serves the group (more than `EXACT_KEYS` keys)."""
        return self._wide is not None

    def cover(self, key: str, zsession: Any) -> None:
        """Receive `key`'s frames from other sessions too (idempotent)."""
        if self._wide is not None or key in self._exact:
            return
        import zenoh

        if len(self._exact) < EXACT_KEYS:
            fanout = self.children[key]
            self._exact[key] = zsession.declare_subscriber(
                key, zenoh.handlers.Callback(lambda sample: self._on_exact(fanout, sample),
                                             indirect=False),
                allowed_origin=zenoh.Locality.REMOTE)
            return
        # Too many keys for a subscriber each: the family's wildcard takes them all over.
        # The exact subscribers hand nothing over once it is declared, so that a frame is
        # not delivered twice (one in flight at that instant may be missed: this happens
        # while nodes subscribe, not while a mission runs).
        self._wide = zsession.declare_subscriber(
            self.keyexpr, zenoh.handlers.Callback(self._on_wide, indirect=False),
            allowed_origin=zenoh.Locality.REMOTE)
        exact, self._exact = self._exact, {}
        for sub in exact.values():
            sub.undeclare()

    def uncover(self, key: str) -> None:
        """Stop receiving `key`'s frames from other sessions (its sender is here now, or
        nobody listens to it any more); the wildcard, once declared, stays until `close`."""
        sub = self._exact.pop(key, None)
        if sub is not None:
            sub.undeclare()

    def close(self) -> None:
        """Undeclare every subscriber of the group."""
        subs = [*self._exact.values(), *([] if self._wide is None else [self._wide])]
        self._exact, self._wide = {}, None
        for sub in subs:
            sub.undeclare()

    def put_here(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        """A frame this session put on `key`: straight to the key's receivers here."""
        fanout = self.children.get(key)
        if fanout is not None:
            self.local += 1
            fanout._hand_over([(fanout, key, payload, attachment)])

    def _on_exact(self, fanout: Fanout, sample: Any) -> None:
        """Zenoh's callback of one exact key, on its receiving thread."""
        if self._wide is not None:  # the wildcard took over
            return
        try:
            self.remote += 1
            fanout._hand_over([sample_item(fanout, sample)])
        except Exception:  # never let an exception unwind into Zenoh's thread
            log.exception("dropping a sample on %s that could not be read", fanout.keyexpr)

    def _on_wide(self, sample: Any) -> None:
        """Zenoh's callback of the family's wildcard, on its receiving thread."""
        try:
            fanout = self.children.get(str(sample.key_expr))
            if fanout is None:
                self.unheard += 1
                return
            self.remote += 1
            fanout._hand_over([sample_item(fanout, sample)])
        except Exception:  # never let an exception unwind into Zenoh's thread
            log.exception("dropping a sample on %s that could not be read", self.keyexpr)


class LocalPut:
    """A sender on one key of a `KeyGroup`'s family: the put goes to Zenoh (recorders,
    tools and other processes see every frame), and to this session's own receivers of the
    key straight from here, without Zenoh's round trip (the group's subscribers are for
    remote origins only). The receivers get the same (key, payload, attachment) that Zenoh
    would have handed them, on the putting thread as Zenoh's local delivery did: each
    still applies its own link model, freshness rules and, in a secure swarm, tag check."""

    __slots__ = ("_groups", "_inner", "_key", "_wildcard")

    def __init__(self, inner: Any, key: str, wildcard: str, groups: dict[str, KeyGroup]
                 ) -> None:
        self._inner = inner
        self._key = key
        self._wildcard = wildcard
        self._groups = groups

    def put(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        self._inner.put(payload, attachment=attachment)
        self.put_here(payload, attachment=attachment)

    def put_zenoh(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        """The Zenoh half of `put` (`put_frames` puts a batch's frames back to back)."""
        self._inner.put(payload, attachment=attachment)

    def put_here(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        """The other half: to this session's own receivers of the key."""
        group = self._groups.get(self._wildcard)
        if group is not None:
            group.put_here(self._key, payload, attachment)

    def undeclare(self) -> None:
        self._inner.undeclare()

    def __getattr__(self, name: str) -> Any:  # the Zenoh publisher's other methods
        return getattr(self._inner, name)


def group_of(keyexpr: str) -> str | None:
    """The family wildcard that names `keyexpr`'s `KeyGroup`, or None: only exact keys of
    one sender or addressee (`qswarm/<s>/<family>/<id>`) are grouped."""
    if "*" in keyexpr or "$" in keyexpr:
        return None
    try:
        parsed = keys.parse_key(keyexpr)
    except ProtocolError:
        return None
    if parsed.broadcast or parsed.node is None or parsed.family in ("alive", "coordinator"):
        return None
    return sys.intern(keyexpr.rsplit("/", 1)[0] + "/*")  # one string a family, not a key
