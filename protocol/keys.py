"""Zenoh key expressions of the protocol: builders, patterns and a parser.

Layout (`<s>` a swarm name, `<id>` a robot id in decimal, 0 = the coordinator):

    qswarm/<s>/<family>/<id>        robot traffic, by its sender (family: a Family value)
    qswarm/<s>/update/<id>          an update addressed to one robot
    qswarm/<s>/update/all           an update for every robot
    qswarm/<s>/update/**            every update (pattern)
    qswarm/<s>/global               mission control, from the coordinator
    qswarm/<s>/alive/robot/<id>     a robot's liveliness token
    qswarm/<s>/alive/coordinator    the coordinator's liveliness token
    qswarm/<s>/coordinator/state    the coordinator's state (queryable)
    qswarm/<s>/coordinator/mission  the mission's parameters (queryable, JSON)
    qswarm/<s>/host/<name>          a process hosting robots: their last reports (queryable)
    qswarm/<s>/gateway/<site>       a site's gateway: its state (queryable, JSON)

A robot's node name (`robot_name`: `robot-<id>`) is the key chunk of its process's host
queryable and of its channel client, and its certificate's common name in a secure swarm.

Beside the swarm's tree, the shared radio channel of a swarm split over processes
(docs/links.md) has its own, so that recorders and observers of `qswarm/<s>/**` never see
its bookkeeping:

    qswarm-channel/<s>/info             the channel service: its profile and clock (queryable)
    qswarm-channel/<s>/job/<client>     frames a process's senders ask the channel to carry
    qswarm-channel/<s>/grant/<client>   the channel's answers to that process
    qswarm-channel/<s>/**               all of it (pattern)

A swarm name is 1 to 64 of `A-Z a-z 0-9 _ -`, so it is one key chunk with no wildcard or
special character. A robot id is written in canonical decimal (no sign, no leading zero).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from protocol.enums import Family
from protocol.errors import ProtocolError
from protocol.messages import U32_MAX
from protocol.registry import MESSAGE_CLASSES, Message

__all__ = [
    "ROOT",
    "ParsedKey",
    "alive_coordinator_key",
    "alive_pattern",
    "alive_robot_key",
    "any_alive_pattern",
    "channel_grant_key",
    "channel_grant_pattern",
    "channel_info_key",
    "channel_job_key",
    "channel_job_pattern",
    "channel_pattern",
    "family_pattern",
    "gateway_key",
    "gateway_pattern",
    "global_key",
    "host_key",
    "host_pattern",
    "key_for",
    "mission_key",
    "mission_start_key",
    "parse_key",
    "robot_key",
    "robot_name",
    "state_key",
    "swarm_of",
    "swarm_pattern",
    "swarm_prefix",
    "update_key",
    "update_pattern",
    "validate_swarm",
]

ROOT = "qswarm"
CHANNEL_ROOT = "qswarm-channel"
ALIVE = "alive"
COORDINATOR = "coordinator"
ALL = "all"
ROBOT_PREFIX = "robot-"

_SWARM = re.compile(r"[A-Za-z0-9_-]{1,64}")
_ROBOT_FAMILIES = frozenset(f.value for f in Family) - {Family.UPDATE.value, Family.GLOBAL.value}


def validate_swarm(name: str) -> str:
    """`name` if it is a valid swarm name: 1 to 64 of A-Z a-z 0-9 _ -.

    Raises ProtocolError("swarm", ...) otherwise.
    """
    if type(name) is not str or _SWARM.fullmatch(name) is None:
        raise ProtocolError("swarm", f"{name!r} is not 1 to 64 of A-Z a-z 0-9 _ -")
    return name


@lru_cache(maxsize=256)
def _base(swarm: str) -> str:
    return f"{ROOT}/{validate_swarm(swarm)}/"


def _prefix(swarm: str) -> str:
    try:
        return _base(swarm)
    except TypeError:  # unhashable
        raise ProtocolError("swarm", f"expected a str, got {type(swarm).__name__}") from None


def _id(name: str, v: object) -> int:
    if type(v) is not int or not 0 <= v <= U32_MAX:
        raise ProtocolError(name, f"{v!r} is not a robot id (an int in [0, {U32_MAX}])")
    return v


def _family(family: Family | str) -> str:
    try:
        return Family(family).value
    except ValueError:
        allowed = ", ".join(f.value for f in Family)
        raise ProtocolError("family", f"{family!r} is not a family; allowed: {allowed}") from None


def robot_name(robot_id: int) -> str:
    """`robot-<robot_id>`, the node name of robot `robot_id` (see the module docstring).

    Raises ProtocolError for an id that is not an int in [0, 2**32 - 1].
    """
    return f"{ROBOT_PREFIX}{_id('robot_id', robot_id)}"


def robot_key(swarm: str, family: Family | str, sender: int) -> str:
    """`qswarm/<swarm>/<family>/<sender>`. Raises ProtocolError for a bad swarm, family or id."""
    return f"{_prefix(swarm)}{_family(family)}/{_id('sender', sender)}"


def update_key(swarm: str, robot: int | None) -> str:
    """`qswarm/<swarm>/update/<robot>`, or `qswarm/<swarm>/update/all` for None."""
    p = _prefix(swarm)
    return f"{p}update/{ALL}" if robot is None else f"{p}update/{_id('robot', robot)}"


def update_pattern(swarm: str) -> str:
    """`qswarm/<swarm>/update/**`: every update, addressed or for all."""
    return f"{_prefix(swarm)}update/**"


def global_key(swarm: str) -> str:
    """`qswarm/<swarm>/global`."""
    return f"{_prefix(swarm)}global"


def alive_robot_key(swarm: str, robot_id: int) -> str:
    """`qswarm/<swarm>/alive/robot/<robot_id>`, a robot's liveliness token."""
    return f"{_prefix(swarm)}{ALIVE}/robot/{_id('robot_id', robot_id)}"


def alive_coordinator_key(swarm: str) -> str:
    """`qswarm/<swarm>/alive/coordinator`, the coordinator's liveliness token."""
    return f"{_prefix(swarm)}{ALIVE}/{COORDINATOR}"


def alive_pattern(swarm: str) -> str:
    """`qswarm/<swarm>/alive/**`: every liveliness token of the swarm."""
    return f"{_prefix(swarm)}{ALIVE}/**"


def any_alive_pattern() -> str:
    """`qswarm/*/alive/**`: every liveliness token of every swarm (which swarms are there)."""
    return f"{ROOT}/*/{ALIVE}/**"


def swarm_of(key: str) -> str | None:
    """The swarm name of a `qswarm/<swarm>/...` key, None for any other key."""
    root, sep, rest = key.partition("/")
    name = rest.split("/", 1)[0]
    return name if root == ROOT and sep and _SWARM.fullmatch(name) else None


def state_key(swarm: str) -> str:
    """`qswarm/<swarm>/coordinator/state`, the coordinator's state queryable."""
    return f"{_prefix(swarm)}{COORDINATOR}/state"


def mission_key(swarm: str) -> str:
    """`qswarm/<swarm>/coordinator/mission`, the queryable of the mission's parameters."""
    return f"{_prefix(swarm)}{COORDINATOR}/mission"


def mission_start_key(swarm: str) -> str:
    """`qswarm/<swarm>/coordinator/start`, the queryable of the MissionStart frame the
    coordinator sent (for a recorder or observer that comes later)."""
    return f"{_prefix(swarm)}{COORDINATOR}/start"


def host_key(swarm: str, name: str) -> str:
    """`qswarm/<swarm>/host/<name>`, the queryable of a process that hosts robots.

    `name` is one key chunk of A-Z a-z 0-9 _ - (as a swarm name). Raises ProtocolError.
    """
    return f"{_prefix(swarm)}host/{_chunk('host', name)}"


def gateway_key(swarm: str, site: int) -> str:
    """`qswarm/<swarm>/gateway/<site>`, the queryable of site `site`'s gateway (gateway
    mode): its state as JSON, which the coordinator waits for before it starts a mission.
    Raises ProtocolError for a bad swarm or site."""
    return f"{_prefix(swarm)}gateway/{_id('site', site)}"


def gateway_pattern(swarm: str) -> str:
    """`qswarm/<swarm>/gateway/*`: every gateway of the swarm."""
    return f"{_prefix(swarm)}gateway/*"


def _chunk(what: str, name: str) -> str:
    if type(name) is not str or _SWARM.fullmatch(name) is None:
        raise ProtocolError(what, f"{name!r} is not 1 to 64 of A-Z a-z 0-9 _ -")
    return name


def _channel_prefix(swarm: str) -> str:
    return f"{CHANNEL_ROOT}/{validate_swarm(swarm)}/"


def channel_pattern(swarm: str) -> str:
    """`qswarm-channel/<swarm>/**`: all of the swarm's channel traffic."""
    return f"{_channel_prefix(swarm)}**"


def channel_info_key(swarm: str) -> str:
    """`qswarm-channel/<swarm>/info`, the queryable of the swarm's channel service."""
    return f"{_channel_prefix(swarm)}info"


def channel_job_key(swarm: str, client: str) -> str:
    """`qswarm-channel/<swarm>/job/<client>`: where process `client` (one key chunk)
    submits its frames to the channel service. Raises ProtocolError."""
    return f"{_channel_prefix(swarm)}job/{_chunk('client', client)}"


def channel_job_pattern(swarm: str) -> str:
    """`qswarm-channel/<swarm>/job/*`: every client's submissions (the service's intake)."""
    return f"{_channel_prefix(swarm)}job/*"


def channel_grant_key(swarm: str, client: str) -> str:
    """`qswarm-channel/<swarm>/grant/<client>`: the channel service's answers to `client`."""
    return f"{_channel_prefix(swarm)}grant/{_chunk('client', client)}"


def channel_grant_pattern(swarm: str) -> str:
    """`qswarm-channel/<swarm>/grant/**`: the channel service's answers to every client."""
    return f"{_channel_prefix(swarm)}grant/**"


def host_pattern(swarm: str) -> str:
    """`qswarm/<swarm>/host/*`: every robot-hosting process of the swarm."""
    return f"{_prefix(swarm)}host/*"


def swarm_prefix(swarm: str) -> str:
    """`qswarm/<swarm>/`: what every key of the swarm starts with (not a key itself)."""
    return _prefix(swarm)


def swarm_pattern(swarm: str) -> str:
    """`qswarm/<swarm>/**`: all of a swarm's traffic."""
    return f"{_prefix(swarm)}**"


def family_pattern(swarm: str, family: Family | str) -> str:
    """`qswarm/<swarm>/<family>/*`: one family from every sender (or every update key).

    For GLOBAL, whose one key has no sender chunk, it is `qswarm/<swarm>/global` itself.
    """
    fam = _family(family)
    if fam == Family.GLOBAL.value:
        return global_key(swarm)
    return f"{_prefix(swarm)}{fam}/*"


def _route(cls: type) -> str | None:
    """The key chunk after the swarm that a class travels on: its family's, with the
    sender's id after it; `global` alone; None for an update (addressed, see update_key)."""
    if cls.FAMILY is Family.UPDATE:
        return None
    if cls.FAMILY is Family.GLOBAL:
        return "global"
    return f"{cls.FAMILY.value}/"


_ROUTES: dict[type, str | None] = {cls: _route(cls) for cls in MESSAGE_CLASSES.values()}


def key_for(msg: Message, swarm: str, sender: int, to: int | None = None) -> str:
    """The key `msg` (a message, or a message class) travels on.

    MixingUpdate and TargetCloud: update_key(swarm, to) (None = all). Mission messages and
    GlobalAlert: global_key(swarm). Everything else: robot_key(swarm, msg.FAMILY, sender).
    Raises ProtocolError for a non-message, a bad swarm or id, or `to` given for a message
    that is not an update.
    """
    cls = msg if isinstance(msg, type) else type(msg)
    try:
        route = _ROUTES[cls]
    except KeyError:
        raise ProtocolError("message", f"{cls.__name__} is not a protocol message") from None
    if route is None:
        return update_key(swarm, to)
    if to is not None:
        raise ProtocolError("to", f"{cls.__name__} is not addressed; only updates take `to`")
    if route == "global":
        return global_key(swarm)
    if type(sender) is not int or not 0 <= sender <= U32_MAX:
        _id("sender", sender)
    return f"{_prefix(swarm)}{route}{sender}"


@dataclass(frozen=True, slots=True)
class ParsedKey:
    """A key of the protocol, taken apart.

    family: a Family value, "alive" or "coordinator". node: the sender for robot traffic,
    the robot for update/<id> and alive/robot/<id>, 0 for alive/coordinator and
    coordinator/state, None for update/all and global. broadcast: True for update/all and
    global.
    """

    swarm: str
    family: str
    node: int | None
    broadcast: bool


def _node(key: str, chunk: str) -> int:
    if not (chunk.isascii() and chunk.isdigit()) or (chunk[0] == "0" and chunk != "0"):
        raise ProtocolError("key", f"{key!r}: {chunk!r} is not a robot id")
    n = int(chunk)
    if n > U32_MAX:
        raise ProtocolError("key", f"{key!r}: robot id {n} > {U32_MAX}")
    return n


def parse_key(key: str) -> ParsedKey:
    """Take a concrete key of the protocol apart (wildcard patterns are not keys).

    Raises ProtocolError("key", ...) for a key that is not one of ours, or
    ProtocolError("swarm", ...) for a bad swarm name.
    """
    if type(key) is not str:
        raise ProtocolError("key", f"expected a str, got {type(key).__name__}")
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != ROOT:
        raise ProtocolError("key", f"{key!r} is not a {ROOT}/<swarm>/... key")
    swarm = validate_swarm(parts[1])
    fam, rest = parts[2], parts[3:]
    if not rest:
        if fam == Family.GLOBAL.value:
            return ParsedKey(swarm, fam, None, True)
    elif len(rest) == 1:
        chunk = rest[0]
        if fam in _ROBOT_FAMILIES:
            return ParsedKey(swarm, fam, _node(key, chunk), False)
        if fam == Family.UPDATE.value:
            if chunk == ALL:
                return ParsedKey(swarm, fam, None, True)
            return ParsedKey(swarm, fam, _node(key, chunk), False)
        if (fam, chunk) in ((ALIVE, COORDINATOR), (COORDINATOR, "state")):
            return ParsedKey(swarm, fam, 0, False)
    elif len(rest) == 2 and fam == ALIVE and rest[0] == "robot":
        return ParsedKey(swarm, fam, _node(key, rest[1]), False)
    raise ProtocolError("key", f"{key!r} is not a key of the protocol")
