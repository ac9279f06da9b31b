"""The frame-tag keys of a secure folder: who signs, who shares a MAC key with whom, who is
revoked (docs/security.md, "Frame tags").

    DIR/<node>.tags      a node's own keys, JSON, mode 0600: its Ed25519 seed (`sign`) and
                         its MAC key (`mac`; the coordinator: the `master` MAC key every
                         robot's is derived from; the channel service and a host: a seed
                         alone, a host's for its batches to the channel service; a
                         gateway: its own MAC key, for its partials, and `macs`, the MAC
                         keys of its site's robots, by id, to check their reports)
    DIR/signers.json     every signer's Ed25519 public key, by node id (0 = coordinator,
                         `channel` = the shared channel's service, `host-K` = a host,
                         `gateway-S` = site S's gateway)
    DIR/revoked.json     the deny list: node names refused from the next round on

The keys are independent of the TLS certificates: a certificate says which router session
a node may open, a tag which node made a frame, end to end through any router.
"""

from __future__ import annotations

import functools
import json
import os
import secrets
from collections.abc import Callable, Iterable
from pathlib import Path

from protocol import gateway_id
from qswarm_net.errors import ConfigError
from qswarm_net.security._names import (
    CHANNEL,
    COORDINATOR,
    GATEWAY,
    HOST,
    gateway_name,
    gateway_robots,
    parse_node,
    robot_name,
)
from qswarm_net.transport import CHANNEL_SIGNER, FrameAuth, host_signer, mac_key_for

SIGNERS = "signers.json"
REVOKED = "revoked.json"
TAGS_SUFFIX = ".tags"


def _seed_and_public() -> tuple[bytes, bytes]:
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

    key = Ed25519PrivateKey.generate()
    seed = key.private_bytes(serialization.Encoding.Raw, serialization.PrivateFormat.Raw,
                             serialization.NoEncryption())
    public = key.public_key().public_bytes(serialization.Encoding.Raw,
                                           serialization.PublicFormat.Raw)
    return seed, public


def _write_private(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _host_id(name: str) -> int:
    """The signer id of host `name` (`host-K`)."""
    return host_signer(int(name.rpartition("-")[2]))


def gateway_tags(master: bytes, site: int, *, gateways: int, robots: int,
                 seed: bytes, generation: Callable[[int], int]) -> bytes:
    """The `.tags` of site `site`'s gateway: its Ed25519 `seed`, its own MAC key (its
    partials: node `gateway_id(site)`, as a robot's) and the MAC keys of its site's robots
    (their reports, which it checks in the coordinator's place), each of its `generation`."""
    node = gateway_id(site)
    macs = {str(i): mac_key_for(master, i, generation(i)).hex()
            for i in gateway_robots(site, gateways=gateways, robots=robots)}
    return json.dumps({"node": gateway_name(site), "id": node, "sign": seed.hex(),
                       "mac": mac_key_for(master, node, generation(node)).hex(),
                       "macs": macs}).encode()


def write_tag_keys(folder: Path, robots: int, hosts: Iterable[str] = (),
                   gateways: int = 0) -> None:
    """Issue the tag keys of a swarm of robots 1..`robots`, `hosts` (host-K names) and the
    gateways of sites 0..`gateways` - 1 into `folder` (new files)."""
    master = secrets.token_bytes(32)
    public: dict[str, str] = {}
    seed, pub = _seed_and_public()
    public["0"] = pub.hex()
    _write_private(folder / f"{COORDINATOR}{TAGS_SUFFIX}", json.dumps(
        {"node": COORDINATOR, "id": 0, "sign": seed.hex(), "master": master.hex()}).encode())
    for robot_id in range(1, robots + 1):
        seed, pub = _seed_and_public()
        public[str(robot_id)] = pub.hex()
        name = robot_name(robot_id)
        _write_private(folder / f"{name}{TAGS_SUFFIX}", json.dumps(
            {"node": name, "id": robot_id, "sign": seed.hex(),
             "mac": mac_key_for(master, robot_id).hex()}).encode())
    for name in hosts:
        seed, pub = _seed_and_public()
        public[name] = pub.hex()
        _write_private(folder / f"{name}{TAGS_SUFFIX}", json.dumps(
            {"node": name, "id": _host_id(name), "sign": seed.hex()}).encode())
    for site in range(gateways):
        seed, pub = _seed_and_public()
        public[gateway_name(site)] = pub.hex()
        _write_private(folder / f"{gateway_name(site)}{TAGS_SUFFIX}", gateway_tags(
            master, site, gateways=gateways, robots=robots, seed=seed,
            generation=lambda _: 0))
    seed, pub = _seed_and_public()
    public[CHANNEL] = pub.hex()
    _write_private(folder / f"{CHANNEL}{TAGS_SUFFIX}", json.dumps(
        {"node": CHANNEL, "id": CHANNEL_SIGNER, "sign": seed.hex()}).encode())
    (folder / SIGNERS).write_text(json.dumps({"schema": 1, "public": public}) + "\n")
    write_revoked(folder, [])


def _read_json(path: Path, what: str) -> dict:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError("secure", f"{path} is missing: the folder has no {what} (make it "
                                    "again with `qswarm secure init --force`)") from None
    except (ValueError, UnicodeDecodeError) as err:
        raise ConfigError("secure", f"{path} is malformed: {err}") from None


def read_revoked(folder: Path) -> frozenset[str]:
    """The node names on the deny list (none when the folder has no list)."""
    path = folder / REVOKED
    if not path.is_file():
        return frozenset()
    try:
        names = json.loads(path.read_text())["revoked"]
        return frozenset(str(n) for n in names)
    except (OSError, ValueError, KeyError, TypeError):
        return frozenset()  # a list being rewritten; the next read sees the whole one


def write_revoked(folder: Path, names: Iterable[str]) -> None:
    """Write the deny list whole (beside it, then renamed into place)."""
    path = folder / REVOKED
    tmp = path.with_name(f".{REVOKED}.{os.getpid()}")
    tmp.write_text(json.dumps({"schema": 1, "revoked": sorted(set(names))}, indent=2) + "\n")
    os.replace(tmp, path)


class _DenyList:
    """The node ids of a folder's deny list, read again whenever the file changes."""

    __slots__ = ("_folder", "_ids", "_stamp")

    def __init__(self, folder: Path) -> None:
        self._folder = folder
        self._stamp: int | None = -1
        self._ids: frozenset[int] = frozenset()

    def __call__(self) -> frozenset[int]:
        try:
            stamp: int | None = (self._folder / REVOKED).stat().st_mtime_ns
        except OSError:
            stamp = None
        if stamp != self._stamp:
            self._stamp, self._ids = stamp, _revoked_ids(self._folder)
        return self._ids


def _revoked_ids(folder: Path) -> frozenset[int]:
    ids = set()
    for name in read_revoked(folder):
        try:
            node = parse_node(name)
        except ConfigError:
            continue
        if node.role == "robot":
            ids.add(node.robot_id)
        elif node.role == COORDINATOR:
            ids.add(0)
        elif node.role == HOST:
            ids.add(_host_id(name))
        elif node.role == GATEWAY:
            ids.add(gateway_id(node.site))
    return frozenset(ids)


def _signer_id(name: str) -> int:
    if name == CHANNEL:
        return CHANNEL_SIGNER
    if name.startswith(f"{HOST}-"):
        return _host_id(name)
    if name.startswith(f"{GATEWAY}-"):
        return gateway_id(int(name.rpartition("-")[2]))
    return int(name)


def _read_signers(folder: Path) -> tuple[dict[int, bytes], dict[int, int]]:
    """Every signer's public key, and each rotated robot's MAC generation."""
    table = _read_json(folder / SIGNERS, "signers' public keys")
    try:
        public = {_signer_id(k): bytes.fromhex(v) for k, v in table["public"].items()}
        generations = {int(k): int(v) for k, v in table.get("generation", {}).items()}
    except (KeyError, ValueError, TypeError, AttributeError) as err:
        raise ConfigError("secure", f"{folder / SIGNERS} is malformed: {err}") from None
    return public, generations


class _Keyring:
    """A folder's `signers.json`, read again whenever the file changes (a key rotated by
    `qswarm secure rotate`); one per folder, shared by every `FrameAuth` of a process."""

    __slots__ = ("_folder", "_generations", "_public", "_stamp", "version")
    _stamp: tuple[int, int, int] | None

    def __init__(self, folder: Path) -> None:
        self._folder = folder
        self._public, self._generations = _read_signers(folder)  # a bad folder fails here
        self._stamp = self._mtime()
        self.version = 0

    def _mtime(self) -> tuple[int, int, int] | None:
        try:
            st = (self._folder / SIGNERS).stat()
        except OSError:
            return None
        return st.st_mtime_ns, st.st_ino, st.st_size

    def current(self) -> int:
        """The version of the keys, moved on when the file changed (and reads whole)."""
        stamp = self._mtime()
        if stamp != self._stamp:
            try:
                self._public, self._generations = _read_signers(self._folder)
            except ConfigError:
                return self.version  # a file being rewritten: the next look sees it whole
            self._stamp = stamp
            self.version += 1
        return self.version

    def public(self, node: int) -> bytes | None:
        return self._public.get(node)

    def generation(self, robot: int) -> int:
        return self._generations.get(robot, 0)


@functools.lru_cache(maxsize=4)
def _keyring(folder: Path) -> _Keyring:
    return _Keyring(folder)


def frame_auth(folder: Path, nodes: Iterable[str]) -> FrameAuth:
    """The `FrameAuth` of a process acting as `nodes` (node names of `folder`): their own
    keys, every signer's public key, the folder's deny list. A process with no node that
    sends (the observer) checks what it can and takes MACs it holds no key for unchecked."""
    signing: dict[int, bytes] = {}
    macs: dict[int, bytes] = {}
    master = None
    names = list(nodes)
    for name in names:
        node = parse_node(name)
        if node.role not in ("robot", COORDINATOR, CHANNEL, HOST, GATEWAY):
            continue
        own = _read_json(folder / f"{name}{TAGS_SUFFIX}", f"frame-tag keys for {name}")
        try:
            node_id = int(own["id"])
            signing[node_id] = bytes.fromhex(own["sign"])
            if "master" in own:
                master = bytes.fromhex(own["master"])
            elif node_id > 0:
                macs[node_id] = bytes.fromhex(own["mac"])
            for robot, mac in own.get("macs", {}).items():  # a gateway: its site's robots
                macs[int(robot)] = bytes.fromhex(mac)
        except (KeyError, ValueError, TypeError) as err:
            raise ConfigError("secure", f"{folder / (name + TAGS_SUFFIX)} is malformed: "
                                        f"{err}") from None
    keyring = _keyring(folder)
    return FrameAuth(signing=signing, macs=macs, master=master, public=keyring.public,
                     revoked=_DenyList(folder), generation=keyring.generation,
                     key_version=keyring.current, readonly=not signing)


def revoke(folder: Path, names: Iterable[str], *, swarm: str, robots: int,
           routers: list[str], hosts: dict[str, tuple[int, ...]], gateways: int = 0,
           reinstate: bool = False) -> frozenset[str]:
    """Put `names` on the folder's deny list (`reinstate`: take them off it) and write the
    routers' access control without the nodes on it (routers read it when they start); the
    whole list. Coordinator, robots and hosts re-read the list while they run."""
    from qswarm_net.security._acl import access_control

    listed = read_revoked(folder)
    denied = listed - frozenset(names) if reinstate else listed | frozenset(names)
    write_revoked(folder, denied)
    acl = access_control(swarm, robots=robots, routers=routers, hosts=hosts,
                         gateways=gateways, revoked=denied)
    for router in routers:
        path = folder / f"{router}.json5"
        lines = path.read_text().splitlines(keepends=True)
        head = "".join(line for line in lines if line.startswith("//"))
        config = json.loads("".join(line for line in lines if not line.startswith("//")))
        config["access_control"] = acl
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_text(head + json.dumps(config, indent=2) + "\n")
        os.replace(tmp, path)
    return denied
