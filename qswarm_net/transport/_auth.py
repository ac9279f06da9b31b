"""End-to-end frame tags: who really sent a sample, checked before anything uses it.

TLS and the routers' access control act hop by hop, so a router (or whoever holds its
key) can forge any frame. In a secure swarm every Zenoh sample a node sends carries, in its
attachment, an **auth block** made with the sender's own key:

    scheme (u8) | counter (u48, little-endian) | tag

appended to the 9-byte fragment header when the sample is a fragment. The tag covers the
key expression, the fragment header (if any), the scheme, the counter and the payload.

- `SIGN` (0xA7): Ed25519, 64 bytes. For what any node may act on and so must be able to
  check without being able to forge: the coordinator's broadcasts (`update/all`,
  `global`, its own `<family>/0` keys) and a robot's frames that its neighbours and the
  other robots read (localization, motion, task, info, roles).
- `MAC` (0xA5): HMAC-SHA256 truncated to 16 bytes (`SHORT_MAC`, 0xA6: to 4 bytes, as
  LoRaWAN's MIC, on links whose frames are at most `SHORT_TAG_MTU` bytes), with a key that
  robot `i` shares with the coordinator alone (and, in gateway mode, with its site's
  gateway). For what only the coordinator (or a site's gateway) reads: a robot's reports
  and status (`quantum/<i>`, `status/<i>`), a gateway's partials (`quantum/<id>` of
  node `gateway_id(site)`, with that gateway's own key), and the coordinator's
  per-robot updates (`update/<i>`).

The same blocks tag what is not a stream of samples (`reply_scheme`):

- **query replies**: the coordinator's queryables (`coordinator/state`, `mission`,
  `start`) are signed by the coordinator, a robot's last report (`host/robot-<id>`) is
  MACed with that robot's key, a site's gateway state (`gateway/<site>`) is signed by
  that gateway (node `gateway_id(site)`), and the channel service's
  `qswarm-channel/<s>/info` is signed by the channel service (`CHANNEL_SIGNER`). A
  querier in a secure swarm sends a random 16-byte nonce as the query's attachment, and
  the tag covers it, so that a reply recorded earlier cannot answer a later query
  (`auth_bad_tag`);
- **the shared channel's batches**: a client's jobs (`job/<node name>`) are signed by
  that node, the service's grants (`grant/<client>`) by the channel service, and both
  pass a replay window as samples do.

The signer of a sample is the node its key names (`expected_sender`: the id a robot key
ends with, 0 on the coordinator's keys), so the block names nobody; the scheme a key must
carry is fixed by the key too, so a weaker tag is never accepted in place of a stronger.

The counter is the sender's clock in units of 10 microseconds since 2015-01-01 (MAVLink
2's signing timestamp), kept rising by one per sample when the clock has not moved, so a
sender that restarts goes on above its old counters. A receiver keeps, per key
(`ReplayWindow`), the highest counter heard and the last `KEPT` counters with their tags:

- a counter above the highest is taken; a window starts at the first counter heard, so
  frames Zenoh keeps for a late joiner (heard first, before the live stream) are taken;
- a copy of a sample seen, or one older than those remembered, is a replay
  (`auth_replay`);
- a validly tagged sample that is no copy, yet carries a counter seen already or behind
  the highest (by more than `REORDER_UNITS`) within the span remembered, is
  **equivocation** (`auth_equivocation`): two holders of one key, which the process
  counts by signer (`FrameAuth.equivocations`);
- a counter more than `ahead_s` ahead of the receiver's clock is refused (`auth_future`),
  so that a thief cannot move the window far ahead to lock the genuine sender out.

Nothing here reads files: `qswarm_net.security` loads the keys and gives them as a
`FrameAuth`.
"""

from __future__ import annotations

import hashlib
import hmac
import threading
import time
from collections import Counter, OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from protocol import MAX_SITES, gateway_id
from qswarm_net.transport._freshness import DEFAULT_AHEAD_S, DEFAULT_MAX_SOURCES, expected_sender

__all__ = [
    "AUTH_CAUSES",
    "BLOCK_BYTES",
    "CHANNEL_SIGNER",
    "COUNTER_EPOCH_S",
    "MAC",
    "NONCE_BYTES",
    "SHORT_MAC",
    "SHORT_TAG_MTU",
    "SIGN",
    "FrameAuth",
    "ReplayWindow",
    "host_signer",
    "mac_key_for",
    "reply_scheme",
    "require_room",
    "scheme_of_key",
]

MAC, SHORT_MAC, SIGN = 0xA5, 0xA6, 0xA7
TAG_BYTES = {MAC: 16, SHORT_MAC: 4, SIGN: 64}
HEAD_BYTES = 7
"""Scheme byte and 48-bit counter."""
BLOCK_BYTES = {scheme: HEAD_BYTES + n for scheme, n in TAG_BYTES.items()}
"""Bytes an auth block adds to a sample: 23 (MAC), 11 (short MAC), 71 (signature)."""
MAX_BLOCK_BYTES = max(BLOCK_BYTES.values())
SHORT_TAG_MTU = 242
"""Links whose frames are at most this many bytes (LoRa, BLE, ZigBee) carry short MACs."""
COUNTER_EPOCH_S = 1_420_070_400
"""2015-01-01T00:00:00Z, the counter's zero (MAVLink 2's signing epoch)."""
_UNITS_PER_S = 100_000
_COUNTER_MAX = (1 << 48) - 1
_FRAGMENT_HEADER = 9
_FRAGMENT_TAG = 0xF1
REORDER_UNITS = 1_000
"""How far (counter units: 10 ms) below the highest counter of a key a sample not seen yet
is still taken, for two threads of one sender that put in the other order."""
KEPT = 8
"""Tags a receiver keeps per key, to tell a copy (a replay) from a second key holder."""
DENY_POLL_S = 0.25
"""Wall seconds between looks at the deny list while samples come in."""
MAC_FAMILIES = frozenset({"quantum", "status"})
CHANNEL_SIGNER = -1
"""The signer id of the shared channel's service (no node id: node ids are unsigned)."""


def host_signer(k: int) -> int:
    """The signer id of host `host-<k>` (-1 - k: no node id, nor the channel's), which
    signs its job batches to the shared channel's service."""
    return -1 - k
NONCE_BYTES = 16
"""The random nonce a secure querier attaches to a query; the replies' tags cover it."""
_ROOT, _CHANNEL_ROOT = "qswarm", "qswarm-channel"
_REPLY_FAMILIES = frozenset({"coordinator", "host", "gateway"})
"""A robot's families that only the coordinator reads: MACs, not signatures."""

AUTH_CAUSES: tuple[str, ...] = (
    "auth_missing", "auth_malformed", "auth_scheme", "auth_no_key", "auth_bad_tag",
    "auth_revoked", "auth_future", "auth_replay", "auth_equivocation",
)
"""Why a receiver refuses a sample before using it (counted in `BusStats.rejected`)."""


def mac_key_for(master: bytes, robot_id: int, generation: int = 0) -> bytes:
    """Robot `robot_id`'s MAC key, derived from the swarm's master MAC key (which only
    the coordinator holds): HMAC-SHA256(master, "qswarm mac robot-<id>"), and after its
    `generation`-th rotation (`qswarm secure rotate`) HMAC-SHA256(master, "qswarm mac
    robot-<id> generation <g>"), so that one robot's key changes and no other's."""
    label = f"qswarm mac robot-{robot_id}"
    if generation:
        label += f" generation {generation}"
    return hmac.digest(master, label.encode(), "sha256")


class _Hmac:
    """HMAC-SHA256 with one key, its padded inner and outer SHA-256 states computed once:
    a tag is then two state copies and two short hashes (about 2 us, against 6 us for
    `hmac.digest`, which sets the key up again each time). The same digest as
    `hmac.digest(key, message, "sha256")`."""

    __slots__ = ("_inner", "_outer")

    def __init__(self, key: bytes) -> None:
        if len(key) > 64:
            key = hashlib.sha256(key).digest()
        key = key.ljust(64, b"\0")
        self._inner = hashlib.sha256(bytes(b ^ 0x36 for b in key))
        self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in key))

    def digest(self, message: bytes) -> bytes:
        inner = self._inner.copy()
        inner.update(message)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.digest()


def scheme_of_key(key: str) -> tuple[int, int, int | None] | None:
    """(signer, "mac" 1 or "sign" 0, the robot whose MAC key is used) for a sample on
    `key`, or None for a key that names no signer (not one of the swarm's data keys)."""
    signer = expected_sender(key)
    if signer is None:
        parts = key.split("/")
        return _channel_scheme(parts) if parts[0] == _CHANNEL_ROOT else None
    parts = key.split("/")
    family = parts[2]
    if family == "update":
        robot = parts[3] if len(parts) == 4 else ""
        if robot.isdigit() and robot.isascii():
            return 0, 1, int(robot)
        return 0, 0, None
    if signer != 0 and family in MAC_FAMILIES:
        return signer, 1, signer
    return signer, 0, None


def _node_of_name(name: str) -> int | None:
    """The signer id of a secure node name that signs: `coordinator` 0, `robot-<id>`,
    `host-<k>` (`host_signer`), `gateway-<site>` (`gateway_id`)."""
    if name == "coordinator":
        return 0
    head, _, digits = name.partition("-")
    if not (digits.isdigit() and digits.isascii()):
        return None
    if head == "robot":
        return int(digits)
    if head == "host" and digits[0] != "0":
        return host_signer(int(digits))
    if head == "gateway" and (digits == "0" or digits[0] != "0") and int(digits) < MAX_SITES:
        return gateway_id(int(digits))
    return None


def _channel_scheme(parts: list[str]) -> tuple[int, int, int | None] | None:
    if len(parts) == 4 and parts[2] == "job":
        node = _node_of_name(parts[3])
        return None if node is None else (node, 0, None)
    if len(parts) == 4 and parts[2] == "grant":
        return CHANNEL_SIGNER, 0, None
    return None


def reply_scheme(key: str) -> tuple[int, int, int | None] | None:
    """As `scheme_of_key`, for a query reply on `key`: the coordinator's queryables
    (signed by 0), a robot's `host/robot-<id>` (its MAC), the channel's `info` (signed by
    `CHANNEL_SIGNER`); None for a reply that names no signer."""
    parts = key.split("/")
    if len(parts) == 3 and parts[0] == _CHANNEL_ROOT and parts[2] == "info":
        return CHANNEL_SIGNER, 0, None
    if len(parts) != 4 or parts[0] != _ROOT or parts[2] not in _REPLY_FAMILIES:
        return None
    if parts[2] == "coordinator":
        return 0, 0, None
    if parts[2] == "gateway":
        node = _node_of_name(f"gateway-{parts[3]}")
        return None if node is None else (node, 0, None)
    node = _node_of_name(parts[3]) if parts[3].startswith("robot-") else None
    return None if node is None else (node, 1, node)


def require_room(link_name: str, mtu: int | None) -> None:
    """Refuse a link whose MTU cannot carry a signed fragment: a secure sender cuts frames
    at the MTU less each fragment's auth block, so that what is on air fits the MTU, and a
    signature's block is `BLOCK_BYTES[SIGN]` (71) bytes. Raises ConfigError("link")."""
    from qswarm_net.errors import ConfigError

    if mtu is not None and mtu <= MAX_BLOCK_BYTES:
        raise ConfigError("link", f"link {link_name!r} carries frames of at most {mtu} B "
                                  f"(max_payload_bytes), no room beside a secure swarm's "
                                  f"{MAX_BLOCK_BYTES}-byte signature; use a link of frames "
                                  f"above {MAX_BLOCK_BYTES} B")


def _counter_now() -> int:
    return (time.time_ns() // 10_000 - COUNTER_EPOCH_S * _UNITS_PER_S) & _COUNTER_MAX


@dataclass(eq=False)
class FrameAuth:
    """The keys one process tags and checks samples with, and what it saw.

    `signing`: node id -> Ed25519 private key (32-byte seed) this process signs for.
    `macs`: robot id -> MAC key this process holds (a robot: its own; `master`: the
    coordinator's master key, from which every robot's is derived). `public`: node id ->
    Ed25519 public key (32 bytes), every signer's; a callable is asked on first use of
    each id. `revoked`: a callable giving the node ids refused now (the deny list),
    asked at most every `DENY_POLL_S`. `generation`: robot id -> how often its MAC key
    was rotated (the coordinator derives each robot's key from `master` with it; None: never).
    `key_version`: a callable giving a token that changes when any signer's key or MAC
    generation was rotated, asked with the deny list: every public key and derived MAC key
    this process had cached is then dropped and asked again, without a restart.
    `short_tags`: tag with `SHORT_MAC`. `readonly`: a
    process that only watches (the observer) takes MACs it holds no key for unchecked,
    counting them `unchecked`; any other refuses them (`auth_no_key`). `ahead_s`: how far a
    counter may run ahead of this host's clock.
    """

    signing: Mapping[int, bytes] = field(default_factory=dict)
    macs: Mapping[int, bytes] = field(default_factory=dict)
    master: bytes | None = None
    public: Mapping[int, bytes] | Callable[[int], bytes | None] = field(default_factory=dict)
    revoked: Callable[[], frozenset[int]] | None = None
    generation: Callable[[int], int] | None = None
    key_version: Callable[[], object] | None = None
    short_tags: bool = False
    readonly: bool = False
    ahead_s: float = DEFAULT_AHEAD_S
    max_sources: int = DEFAULT_MAX_SOURCES

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._signers: dict[int, Any] = {}
        self._verifiers: dict[int, Any] = {}
        self._mac_cache: dict[int, _Hmac] = {}
        self._counters: dict[int, int] = {}
        self._schemes: dict[str, tuple[int, int, int | None] | None] = {}
        self._memo: tuple[Any, ...] = (None, None, None, None)
        self._denied: frozenset[int] = frozenset()
        self._denied_at = -1.0
        self._version = None if self.key_version is None else self.key_version()
        self.equivocations: Counter = Counter()
        """Signer -> samples that showed its key in two hands (`auth_equivocation`)."""
        self.unchecked = 0

    # -- keys -------------------------------------------------------------------------

    def _scheme(self, key: str) -> tuple[int, int, int | None] | None:
        rule = self._schemes.get(key, False)
        if rule is False:
            rule = scheme_of_key(key)
            if len(self._schemes) < 4 * self.max_sources:
                self._schemes[key] = rule
        return rule  # type: ignore[return-value]

    def _mac_key(self, robot: int) -> _Hmac | None:
        mac = self._mac_cache.get(robot)
        if mac is None:
            raw = self.macs.get(robot)
            if raw is None and self.master is not None:
                generation = 0 if self.generation is None else self.generation(robot)
                raw = mac_key_for(self.master, robot, generation)
            if raw is None:
                return None
            mac = _Hmac(raw)
            if len(self._mac_cache) < self.max_sources:
                self._mac_cache[robot] = mac
        return mac

    def _signer(self, node: int) -> Any:
        signer = self._signers.get(node)
        if signer is None:
            seed = self.signing.get(node)
            if seed is None:
                return None
            from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

            signer = self._signers[node] = Ed25519PrivateKey.from_private_bytes(seed)
        return signer

    def _verifier(self, node: int) -> Any:
        verifier = self._verifiers.get(node)
        if verifier is None:
            public = self.public(node) if callable(self.public) else self.public.get(node)
            if public is None:
                return None
            from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

            verifier = Ed25519PublicKey.from_public_bytes(public)
            if len(self._verifiers) < self.max_sources:
                self._verifiers[node] = verifier
        return verifier

    def denied(self, *, now: bool = False) -> frozenset[int]:
        """The node ids refused now (the deny list, asked at most every `DENY_POLL_S`, or at
        once with `now`: the coordinator asks once a round)."""
        if self.revoked is None:
            return frozenset()
        t = time.monotonic()
        if now or t - self._denied_at >= DENY_POLL_S:
            self._denied_at = t
            self._denied = self.revoked()
            if self.key_version is not None:
                version = self.key_version()
                if version != self._version:
                    self._version = version
                    self._forget_keys()
        return self._denied

    def _forget_keys(self) -> None:
        """Drop the public keys and derived MAC keys asked so far (a key was rotated): each
        is asked again on its next use. Replaced whole, for readers on other threads."""
        self._verifiers = {}
        self._mac_cache = {}
        self._memo = (None, None, None, None)

    def block_bytes(self, key: str, *, short: bool = False) -> int:
        """The bytes of the auth block a sample on `key` carries (0 for a key that names no
        signer): what a link charges airtime for beside the payload."""
        rule = self._scheme(key)
        if rule is None:
            return 0
        if not rule[1]:
            return BLOCK_BYTES[SIGN]
        return BLOCK_BYTES[SHORT_MAC if short or self.short_tags else MAC]

    def can_send(self, node: int | None, key: str) -> bool:
        """Whether this process holds the key that `node`'s samples on `key` need (`node`
        None: the node the key names, as `seal_named` tags)."""
        rule = self._scheme(key)
        if rule is None:
            return False
        if node is None:
            node = rule[0]
        return (self._mac_key(rule[2]) if rule[1] else self._signer(node)) is not None

    # -- sending ------------------------------------------------------------------------

    def seal(self, node: int, key: str, payload: bytes, fragment: bytes | None, *,
             short: bool = False) -> bytes | None:
        """The attachment of a sample of node `node` on `key`: the fragment header (if
        any) and the auth block (`short`: a MAC of 4 bytes, for a link of small frames). A
        key that names no signer gets `fragment` unchanged.

        Raises KeyError when this process holds no key for `node` on `key`."""
        rule = self._scheme(key)
        if rule is None:
            return fragment
        return self._seal(rule, node, key, payload, fragment, short or self.short_tags, b"")

    def seal_named(self, key: str, payload: bytes) -> bytes | None:
        """The auth block of a sample on `key` by the node the key names (the shared
        channel's job and grant batches); None for a key that names no signer.

        Raises KeyError when this process holds no key for that node."""
        rule = self._scheme(key)
        return None if rule is None else self._seal(rule, rule[0], key, payload, None,
                                                    False, b"")

    def seal_reply(self, key: str, payload: bytes, nonce: bytes) -> bytes | None:
        """The auth block of a reply on `key` to a query that carried `nonce` (b"" for a
        query without one); None for a reply that names no signer (`reply_scheme`).

        Raises KeyError when this process holds no key for the node the key names."""
        rule = reply_scheme(key)
        return None if rule is None else self._seal(rule, rule[0], key, payload, None,
                                                    False, nonce)

    def _seal(self, rule: tuple[int, int, int | None], node: int, key: str, payload: bytes,
              fragment: bytes | None, short: bool, context: bytes) -> bytes:
        with self._lock:
            counter = max(_counter_now(), self._counters.get(node, -1) + 1) & _COUNTER_MAX
            self._counters[node] = counter
        if rule[1]:
            scheme = SHORT_MAC if short else MAC
            head = (fragment or b"") + bytes((scheme,)) + counter.to_bytes(6, "little")
            mac = self._mac_key(rule[2])  # type: ignore[arg-type]
            if mac is None:
                raise KeyError(f"no MAC key for robot {rule[2]} (sending on {key})")
            tag = mac.digest(b"".join((key.encode(), b"\0", context, head, payload))
                             )[: TAG_BYTES[scheme]]
            return head + tag
        signer = self._signer(node)
        if signer is None:
            raise KeyError(f"no signing key for node {node} (sending on {key})")
        head = (fragment or b"") + bytes((SIGN,)) + counter.to_bytes(6, "little")
        return head + signer.sign(b"".join((key.encode(), b"\0", context, head, payload)))

    # -- receiving ----------------------------------------------------------------------

    def check(self, key: str, payload: bytes,
              attachment: bytes | None) -> tuple[int, int, bytes, bytes | None] | str:
        """(signer, counter, tag, the fragment header or None) of a validly tagged sample
        (a 4-byte MAC's tag is 4 bytes long),
        or why it is refused (`AUTH_CAUSES`). Thread-safe; the last few samples' answers
        are remembered by identity, so a sample fanned out to many receivers of this
        process is checked once."""
        memo = self._memo
        for i in range(0, len(memo), 4):
            if memo[i] is payload and memo[i + 1] is attachment and memo[i + 2] == key:
                return memo[i + 3]
        verdict = self._check(key, payload, attachment)
        self._memo = (payload, attachment, key, verdict, *memo[:12])
        return verdict

    def check_reply(self, key: str, payload: bytes, attachment: bytes | None,
                    nonce: bytes) -> int | str:
        """The signer of a validly tagged reply on `key` to a query that carried `nonce`,
        or why it is refused (`AUTH_CAUSES`). A reply recorded earlier answered another
        nonce: `auth_bad_tag`. Replies are never fragments nor short MACs."""
        rule = reply_scheme(key)
        if rule is None:
            return "auth_scheme"
        verdict = self._check(key, payload, attachment, rule, nonce)
        if type(verdict) is str:
            return verdict
        signer, _, tag, fragment = verdict  # type: ignore[misc]
        if fragment is not None:
            return "auth_malformed"
        if len(tag) == TAG_BYTES[SHORT_MAC]:
            return "auth_scheme"
        return signer

    def _check(self, key: str, payload: bytes, attachment: bytes | None,
               rule: tuple[int, int, int | None] | None = None,
               context: bytes = b"") -> tuple[int, int, bytes, bytes | None] | str:
        if rule is None:
            rule = self._scheme(key)
        if rule is None:
            return "auth_scheme"
        if attachment is None:
            return "auth_missing"
        start = 0
        if (len(attachment) > _FRAGMENT_HEADER + HEAD_BYTES
                and attachment[0] == _FRAGMENT_TAG and attachment[_FRAGMENT_HEADER] in TAG_BYTES):
            start = _FRAGMENT_HEADER
        scheme = attachment[start] if len(attachment) > start else -1
        size = TAG_BYTES.get(scheme)
        if size is None or len(attachment) != start + HEAD_BYTES + size:
            return "auth_malformed"
        signer, mac_rule, robot = rule
        if (scheme != SIGN) != bool(mac_rule):
            return "auth_scheme"
        if signer in self.denied() or (robot is not None and robot in self.denied()):
            return "auth_revoked"
        head_end = start + HEAD_BYTES
        head, tag = attachment[:head_end], attachment[head_end:]
        message = b"".join((key.encode(), b"\0", context, head, payload))
        if scheme == SIGN:
            verifier = self._verifier(signer)
            if verifier is None:
                return "auth_no_key"
            from cryptography.exceptions import InvalidSignature

            try:
                verifier.verify(tag, message)
            except InvalidSignature:
                return "auth_bad_tag"
        else:
            mac = self._mac_key(robot)  # type: ignore[arg-type]
            if mac is None:
                if not self.readonly:
                    return "auth_no_key"
                self.unchecked += 1
            elif not hmac.compare_digest(mac.digest(message)[:size], tag):
                return "auth_bad_tag"
        counter = int.from_bytes(attachment[start + 1:head_end], "little")
        if counter > _counter_now() + int(self.ahead_s * _UNITS_PER_S):
            return "auth_future"
        return signer, counter, tag, attachment[:start] if start else None

    def window(self, *, short: bool = False) -> ReplayWindow:
        """A new receiver's replay window; `short`: it takes 4-byte MACs (a link of small
        frames), which any other receiver refuses (`auth_scheme`)."""
        return ReplayWindow(self, short=short)


class ReplayWindow:
    """One receiver's counters per key (see the module docstring): `admit(key, payload,
    attachment)` gives `(fragment header or None,)` for a fresh, validly tagged sample, or
    the cause (a str) to count and drop it for. Bounded: at most `auth.max_sources` keys,
    the least recently heard forgotten first, and `KEPT` tags a key."""

    __slots__ = ("_auth", "_keys", "_short")

    def __init__(self, auth: FrameAuth, *, short: bool = False) -> None:
        self._auth = auth
        self._short = short
        self._keys: OrderedDict[str, list] = OrderedDict()  # key -> [highest, {counter: tag}]

    def admit(self, key: str, payload: bytes,
              attachment: bytes | None) -> tuple[bytes | None] | str:
        verdict = self._auth.check(key, payload, attachment)
        if type(verdict) is str:
            return verdict
        signer, counter, tag, fragment = verdict  # type: ignore[misc]
        if len(tag) == TAG_BYTES[SHORT_MAC] and not self._short:
            return "auth_scheme"
        table = self._keys
        state = table.get(key)
        if state is None:
            if len(table) >= self._auth.max_sources:
                table.popitem(last=False)
            table[key] = [counter, {counter: tag}]
            return (fragment,)
        table.move_to_end(key)
        highest, tags = state
        if counter > highest:
            state[0] = counter
        elif counter in tags:
            return "auth_replay" if tags[counter] == tag else self._equivocation(signer)
        elif counter <= highest - REORDER_UNITS:
            # behind the window: a replay of a sample older than those remembered, or a
            # sample never seen from within the span remembered (a second key holder)
            return self._equivocation(signer) if counter > next(iter(tags)) else "auth_replay"
        tags[counter] = tag
        if len(tags) > KEPT:
            del tags[next(iter(tags))]
        return (fragment,)

    def _equivocation(self, signer: int) -> str:
        auth = self._auth
        with auth._lock:
            auth.equivocations[signer] += 1
        return "auth_equivocation"
