"""The nodes of a secure swarm and their names: each name is a certificate's common name
and the stem of its files in the secure folder."""

from __future__ import annotations

import re
from dataclasses import dataclass

from protocol.keys import ROBOT_PREFIX, robot_name
from qswarm_net.errors import ConfigError

__all__ = ["CHANNEL", "COORDINATOR", "GATEWAY", "HOST", "OBSERVER", "ROUTER", "Node",
           "gateway_name", "gateway_robots", "host_names", "parse_node", "robot_name",
           "router_names"]

ROUTER = "router"
COORDINATOR = "coordinator"
CHANNEL = "channel"
OBSERVER = "observer"
HOST = "host"
GATEWAY = "gateway"

_ROBOT = re.compile(re.escape(ROBOT_PREFIX) + r"([1-9][0-9]*)")
_ROUTER = re.compile(r"router(?:-([1-9][0-9]*))?")
_HOST = re.compile(r"host-[1-9][0-9]*")
_GATEWAY = re.compile(r"gateway-(0|[1-9][0-9]*)")


@dataclass(frozen=True, slots=True)
class Node:
    """One node: `name` (the common name), `role` (router, coordinator, channel, robot,
    host, gateway, observer) and, for a robot, its id, for a gateway its site. A host is a
    process of many robots with one certificate and one session (`host-K`); a gateway
    (`gateway-S`, sites from 0) sums the reports of site S's robots (gateway mode)."""

    name: str
    role: str
    robot_id: int | None = None
    site: int | None = None


def router_names(count: int) -> list[str]:
    """`router` alone, or `router-1` ... `router-K` for a mesh of K routers."""
    return [ROUTER] if count == 1 else [f"{ROUTER}-{k}" for k in range(1, count + 1)]


def host_names(count: int) -> list[str]:
    """`host-1` ... `host-K`."""
    return [f"{HOST}-{k}" for k in range(1, count + 1)]


def gateway_name(site: int) -> str:
    """`gateway-<site>`: the node of site `site`'s gateway."""
    return f"{GATEWAY}-{site}"


def gateway_robots(site: int, *, gateways: int, robots: int) -> range:
    """The robots of 1..`robots` in site `site` of `gateways` (robot i is in site i mod
    `gateways`, as `protocol.site_of`): those whose reports site `site`'s gateway checks."""
    return range(site or gateways, robots + 1, gateways)


def parse_node(name: str) -> Node:
    """The Node named `name`; ConfigError("as") when it is not a node name."""
    if name in (COORDINATOR, CHANNEL, OBSERVER):
        return Node(name, name)
    if _ROUTER.fullmatch(name):
        return Node(name, ROUTER)
    if _HOST.fullmatch(name):
        return Node(name, HOST)
    match = _GATEWAY.fullmatch(name)
    if match:
        return Node(name, GATEWAY, site=int(match.group(1)))
    match = _ROBOT.fullmatch(name)
    if match:
        return Node(name, "robot", int(match.group(1)))
    raise ConfigError("as", f"{name!r} is not a node: router, router-K, coordinator, "
                            "channel, robot-ID, host-K, gateway-S or observer")
