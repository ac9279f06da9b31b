"""A secure folder: the CA, each node's certificate, key and Zenoh config, and a manifest.

    DIR/ca.crt  ca.key             the certificate authority (keep ca.key off the robots)
    DIR/<node>.crt <node>.key      a node's certificate (CN = node) and key (mode 0600)
    DIR/<node>.json5               its complete Zenoh config (zenoh.Config.from_file)
    DIR/secure.json                swarm, robots, routers and their endpoints, hosts, gateways
    DIR/<node>.tags, signers.json  the frame-tag keys (`_tags`), revoked.json the deny list

The folder is written whole or not at all: it is built next to DIR and renamed into place.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from protocol import MAX_SITES
from protocol.keys import validate_swarm
from qswarm_net.errors import ConfigError, ProtocolError
from qswarm_net.security._acl import access_control
from qswarm_net.security._certs import CertificateAuthority
from qswarm_net.security._configs import client_config, router_config
from qswarm_net.security._names import (
    CHANNEL,
    COORDINATOR,
    OBSERVER,
    gateway_name,
    parse_node,
    robot_name,
    router_names,
)
from qswarm_net.security._tags import write_tag_keys

MANIFEST = "secure.json"
CA_CERT = "ca.crt"
CA_KEY = "ca.key"
DEFAULT_PORT = 7447
MAX_ROBOTS = 100_000
MAX_ROUTERS = 64


@dataclass(frozen=True, slots=True)
class SecureLayout:
    """What `init_secure` writes: the swarm, its robots, each router's endpoint, the
    hosts (processes of many robots: one certificate and session each) with their ids, and
    the gateways of sites 0..`gateways` - 1 (gateway mode: robot i in site i mod K)."""

    swarm: str
    robots: int
    routers: dict[str, str]  # name -> tls/ endpoint it listens on
    hosts: dict[str, tuple[int, ...]] = field(default_factory=dict)  # name -> robot ids
    gateways: int = 0

    def nodes(self) -> list[str]:
        return [*self.routers, COORDINATOR, CHANNEL,
                *(robot_name(i) for i in range(1, self.robots + 1)), *self.hosts,
                *(gateway_name(s) for s in range(self.gateways)), OBSERVER]


def _write_private(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _router_hosts(addresses: list[str], count: int) -> list[str]:
    if not addresses:
        return ["127.0.0.1"] * count
    if len(addresses) == 1:
        return addresses * count
    if len(addresses) != count:
        raise ConfigError("address", f"{len(addresses)} addresses given for {count} routers: "
                                     "give one for all, or one per router")
    return addresses


def plan(*, robots: int, swarm: str = "default", routers: int = 1,
         addresses: list[str] | None = None, port: int = DEFAULT_PORT,
         hosts: dict[str, tuple[int, ...]] | None = None, gateways: int = 0) -> SecureLayout:
    """The layout of a secure swarm; ConfigError names a bad argument.

    Router k (1-based) listens on `tls/<address>:<port + k - 1>`: `addresses` gives one
    host for every router or one per router (default 127.0.0.1). `hosts`: name
    (`host-K`) -> the robots (any set of 1..`robots`) that host speaks for. `gateways`:
    gateway mode's sites, `gateway-0` .. `gateway-<K-1>` (a mission's `--gateways K`).
    """
    if type(robots) is not int or not 1 <= robots <= MAX_ROBOTS:
        raise ConfigError("robots", f"{robots!r} is not a whole number in [1, {MAX_ROBOTS}]")
    if type(routers) is not int or not 1 <= routers <= MAX_ROUTERS:
        raise ConfigError("routers", f"{routers!r} is not a whole number in [1, {MAX_ROUTERS}]")
    if type(port) is not int or not 1 <= port <= 65_535 - routers + 1:
        raise ConfigError("port", f"{port!r} is not a TCP port in [1, 65535] (with room for "
                                  f"{routers} routers)")
    try:
        swarm = validate_swarm(swarm)
    except ProtocolError as err:
        raise ConfigError("swarm", err.reason) from err
    if type(gateways) is not int or not 0 <= gateways <= MAX_SITES:
        raise ConfigError("gateways", f"{gateways!r} is not a whole number in [0, {MAX_SITES}]")
    names = router_names(routers)
    router_hosts = _router_hosts(list(addresses or []), routers)
    endpoints = {}
    for k, (name, host) in enumerate(zip(names, router_hosts, strict=True)):
        shown = f"[{host}]" if ":" in host else host
        endpoints[name] = f"tls/{shown}:{port + k}"
    for name, ids in (hosts or {}).items():
        if parse_node(name).role != "host":
            raise ConfigError("hosts", f"{name!r} is not a host name (host-K)")
        if not ids or not all(type(i) is int and 1 <= i <= robots for i in ids):
            raise ConfigError("hosts", f"{name} needs robot ids in [1, {robots}]")
    return SecureLayout(swarm=swarm, robots=robots, routers=endpoints,
                        hosts={k: tuple(sorted(set(v))) for k, v in (hosts or {}).items()},
                        gateways=gateways)


def _preferred(endpoints: list[str], index: int) -> list[str]:
    """Every router endpoint, starting with router `index` (mod K): robot i prefers router
    i (mod K), the coordinator and the observer the first; each falls back on the others."""
    k = index % len(endpoints)
    return endpoints[k:] + endpoints[:k]


def _write_folder(folder: Path, final: Path, layout: SecureLayout) -> None:
    ca = CertificateAuthority(f"qswarm {layout.swarm} CA")
    (folder / CA_CERT).write_bytes(ca.certificate)
    _write_private(folder / CA_KEY, ca.key)
    ca_path = str(final / CA_CERT)
    endpoints = list(layout.routers.values())
    acl = access_control(layout.swarm, robots=layout.robots, routers=list(layout.routers),
                         hosts=layout.hosts, gateways=layout.gateways)

    def issue(name: str, hosts: list[str] | None = None) -> tuple[str, str]:
        issued = ca.issue(name, hosts=hosts)
        (folder / f"{name}.crt").write_bytes(issued.certificate)
        _write_private(folder / f"{name}.key", issued.key)
        return str(final / f"{name}.crt"), str(final / f"{name}.key")

    def write_config(name: str, config: dict) -> None:
        text = f"// Zenoh config of node {name!r} of swarm {layout.swarm!r} (qswarm secure init)\n"
        (folder / f"{name}.json5").write_text(text + json.dumps(config, indent=2) + "\n")

    for k, (name, endpoint) in enumerate(layout.routers.items()):
        host = endpoint.split("/", 1)[1].rsplit(":", 1)[0].strip("[]")
        cert, key = issue(name, [host, "localhost"])
        write_config(name, router_config(ca=ca_path, cert=cert, key=key, listen=endpoint,
                                         connect=endpoints[:k], access_control=acl))
    nodes = [(COORDINATOR, 0), (CHANNEL, 0),
             *((robot_name(i), i - 1) for i in range(1, layout.robots + 1)),
             *((name, ids[0] - 1) for name, ids in layout.hosts.items()),
             *((gateway_name(site), site) for site in range(layout.gateways)), (OBSERVER, 0)]
    for name, index in nodes:
        cert, key = issue(name)
        write_config(name, client_config(ca=ca_path, cert=cert, key=key,
                                         connect=_preferred(endpoints, index)))
    write_tag_keys(folder, layout.robots, layout.hosts, layout.gateways)
    manifest = {"schema": 1, "swarm": layout.swarm, "robots": layout.robots,
                "routers": layout.routers,
                "hosts": {name: list(ids) for name, ids in layout.hosts.items()},
                "gateways": layout.gateways}
    (folder / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")


def init_secure(directory: str | os.PathLike, layout: SecureLayout, *,
                force: bool = False) -> Path:
    """Write the secure folder of `layout` at `directory`; its absolute path.

    Raises ConfigError("dir") when `directory` exists and is not empty (unless `force`,
    which replaces it). Nothing half-written is left: the folder is built beside
    `directory` and renamed into place.
    """
    final = Path(directory).absolute()
    if final.exists() and not final.is_dir():
        raise ConfigError("dir", f"{final} exists and is not a folder")
    if final.is_dir() and any(final.iterdir()) and not force:
        raise ConfigError("dir", f"{final} is not empty (give --force to replace it)")
    final.parent.mkdir(parents=True, exist_ok=True)
    building = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        os.chmod(building, 0o700)
        _write_folder(building, final, layout)
        old = None
        if final.exists():
            old = final.with_name(f".{final.name}.old-{os.getpid()}")
            final.rename(old)
        building.rename(final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise
    return final
