"""Partial key rotation: new keys for some robots or hosts of a secure folder, the rest of
the swarm untouched (`qswarm secure rotate`, docs/security.md).

A rotated robot gets a new certificate and TLS key (same common name, signed by the
folder's CA), a new Ed25519 seed and a new MAC key: its MAC key's generation goes up by one
in `signers.json`, from which the coordinator derives it again off its master key. A
rotated host gets a new certificate, TLS key and Ed25519 seed, and its robots new tag keys
(the host held them). Every other file is left byte for byte. `signers.json` is written
last, whole: running processes read it again within a deny-list poll and from then on
refuse frames made with the old keys (`auth_bad_tag`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from qswarm_net.errors import ConfigError
from qswarm_net.security._certs import CertificateAuthority
from qswarm_net.security._folder import CA_CERT, CA_KEY
from qswarm_net.security._names import COORDINATOR, HOST, parse_node, robot_name
from qswarm_net.security._tags import SIGNERS, TAGS_SUFFIX, _host_id, _seed_and_public
from qswarm_net.transport import mac_key_for

ROTATABLE = ("robot", HOST)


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


def rotate(folder: Path, names: Iterable[str], *,
           hosts: dict[str, tuple[int, ...]]) -> list[str]:
    """Give the nodes `names` (robot-ID, host-K) of `folder` new keys; the nodes whose
    files changed, in order. ConfigError("node") for a node that cannot be rotated alone
    (the coordinator's master key is every robot's MAC key: `secure init --force`)."""
    robots: list[int] = []
    certified: list[str] = []
    signers: list[str] = []
    for name in names:
        node = parse_node(name)
        if node.role not in ROTATABLE:
            raise ConfigError("node", f"{name!r}: only robot-ID or host-K can be rotated "
                                      "alone; new keys for every node: secure init --force")
        certified.append(name)
        if node.role == HOST:
            signers.append(name)
            robots += hosts.get(name, ())
        else:
            assert node.robot_id is not None
            robots.append(node.robot_id)
    robots = sorted(set(robots))
    ca = CertificateAuthority.load(_read(folder / CA_CERT, CA_CERT),
                                   _read(folder / CA_KEY, CA_KEY))
    own = json.loads(_read(folder / f"{COORDINATOR}{TAGS_SUFFIX}", "the master MAC key"))
    master = bytes.fromhex(own["master"])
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
        _replace_private(folder / f"{name}{TAGS_SUFFIX}", json.dumps(
            {"node": name, "id": _host_id(name), "sign": seed.hex()}).encode())
        public[name] = pub.hex()
    for name in dict.fromkeys(certified):
        issued = ca.issue(name)
        _replace_private(folder / f"{name}.key", issued.key)
        _replace_private(folder / f"{name}.crt", issued.certificate)
        (folder / f"{name}.crt").chmod(0o644)
    _replace_private(folder / SIGNERS, (json.dumps(table) + "\n").encode())
    (folder / SIGNERS).chmod(0o644)
    return [*dict.fromkeys(certified), *(robot_name(i) for i in robots
                                         if robot_name(i) not in certified)]
