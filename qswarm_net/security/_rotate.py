"""Partial key rotation: new keys for some robots, hosts or gateways of a secure folder, the rest of
the swarm untouched (`qswarm secure rotate`, docs/security.md).

A rotated robot gets a new certificate and TLS key (same common name, signed by the
folder's CA), a new Ed25519 seed and a new MAC key: its MAC key's generation goes up by one
in `signers.json`, from which the coordinator derives it again off its master key. A
rotated host gets a new certificate, TLS key and Ed25519 seed, and its robots new tag keys
(the host held them). A rotated gateway gets a new certificate, TLS key, Ed25519 seed and
MAC key (its generation up by one, as a robot's). A gateway holds the MAC keys of its
site's robots: its `.tags` is written again whenever one of them is rotated (the gateway
takes them when it restarts). Every other file is left byte for byte. `signers.json` is written
last, whole: running processes read it again within a deny-list poll and from then on
refuse frames made with the old keys (`auth_bad_tag`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from protocol import gateway_id, site_of
from qswarm_net.errors import ConfigError
from qswarm_net.security._certs import CertificateAuthority
from qswarm_net.security._folder import CA_CERT, CA_KEY
from qswarm_net.security._names import (
    COORDINATOR,
    GATEWAY,
    HOST,
    gateway_name,
    parse_node,
    robot_name,
)
from qswarm_net.security._tags import (
    SIGNERS,
    TAGS_SUFFIX,
    _host_id,
    _seed_and_public,
    gateway_tags,
)
from qswarm_net.transport import mac_key_for

ROTATABLE = ("robot", HOST, GATEWAY)


def _replace_private(path: Path, data: bytes) -> None:
    """Write `path` anew, mode 0600, beside it then renamed (never half-written)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ConfigError("dir", f"{path} is missing: rotating keys needs {what} (run it "
                                 "where the folder was made)") from None


def rotate(folder: Path, names: Iterable[str], *, hosts: dict[str, tuple[int, ...]],
           gateways: int = 0, robots_total: int = 0) -> list[str]:
    """Give the nodes `names` (robot-ID, host-K, gateway-S) of `folder` new keys; the
    nodes whose files changed, in order (the gateways of `gateways` sites, over robots
    1..`robots_total`, whose robots' MAC keys changed among them). ConfigError("node")
    for a node that cannot be rotated alone (the coordinator's master key is every robot's
    MAC key: `secure init --force`)."""
    robots: list[int] = []
    certified: list[str] = []
    signers: list[str] = []
    sites: set[int] = set()  # the gateways whose .tags are written again
    for name in names:
        node = parse_node(name)
        if node.role not in ROTATABLE:
            raise ConfigError("node", f"{name!r}: only robot-ID, host-K or gateway-S can be "
                                      "rotated alone; new keys for every node: secure init "
                                      "--force")
        certified.append(name)
        if node.role == HOST:
            signers.append(name)
            robots += hosts.get(name, ())
        elif node.role == GATEWAY:
            assert node.site is not None
            signers.append(name)
            sites.add(node.site)
        else:
            assert node.robot_id is not None
            robots.append(node.robot_id)
    robots = sorted(set(robots))
    ca = CertificateAuthority.load(_read(folder / CA_CERT, CA_CERT),
                                   _read(folder / CA_KEY, CA_KEY))
    master = bytes.fromhex(json.loads(_read(folder / f"{COORDINATOR}{TAGS_SUFFIX}",
                                            "the master MAC key"))["master"])
    own: dict[str, bytes] = {}  # a rotated gateway's new seed
    table = json.loads(_read(folder / SIGNERS, SIGNERS))
    public: dict = table["public"]
    generation: dict = table.setdefault("generation", {})
    for robot_id in robots:
        g = int(generation.get(str(robot_id), 0)) + 1
        seed, pub = _seed_and_public()
        name = robot_name(robot_id)
        _replace_private(folder / f"{name}{TAGS_SUFFIX}", json.dumps(
            {"node": name, "id": robot_id, "sign": seed.hex(),
             "mac": mac_key_for(master, robot_id, g).hex()}).encode())
        public[str(robot_id)], generation[str(robot_id)] = pub.hex(), g
    for name in signers:
        seed, pub = _seed_and_public()
        public[name] = pub.hex()
        node = parse_node(name)
        if node.role == GATEWAY:
            assert node.site is not None
            gid = gateway_id(node.site)
            generation[str(gid)] = int(generation.get(str(gid), 0)) + 1
            own[name] = seed
            continue
        _replace_private(folder / f"{name}{TAGS_SUFFIX}", json.dumps(
            {"node": name, "id": _host_id(name), "sign": seed.hex()}).encode())
    if gateways:
        sites |= {int(site_of(i, gateways)) for i in robots}
    for site in sorted(sites):
        name = gateway_name(site)
        seed = own.get(name)
        if seed is None:  # its robots' keys changed, its own did not
            seed = bytes.fromhex(json.loads(_read(folder / f"{name}{TAGS_SUFFIX}",
                                                  f"{name}'s tag keys"))["sign"])
        _replace_private(folder / f"{name}{TAGS_SUFFIX}", gateway_tags(
            master, site, gateways=gateways, robots=robots_total, seed=seed,
            generation=lambda i: int(generation.get(str(i), 0))))
    for name in dict.fromkeys(certified):
        issued = ca.issue(name)
        _replace_private(folder / f"{name}.key", issued.key)
        _replace_private(folder / f"{name}.crt", issued.certificate)
        (folder / f"{name}.crt").chmod(0o644)
    _replace_private(folder / SIGNERS, (json.dumps(table) + "\n").encode())
    (folder / SIGNERS).chmod(0o644)
    changed = [*dict.fromkeys(certified), *(robot_name(i) for i in robots
                                            if robot_name(i) not in certified)]
    return [*changed, *(gateway_name(s) for s in sorted(sites) if gateway_name(s) not in changed)]
