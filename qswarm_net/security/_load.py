"""Reading a secure folder back: the manifest, and a node's session configuration."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from qswarm_net.errors import ConfigError
from qswarm_net.security._folder import CA_CERT, MANIFEST
from qswarm_net.security._names import HOST, ROUTER, Node, parse_node, robot_name
from qswarm_net.security._tags import frame_auth
from qswarm_net.transport import SessionConfig


@dataclass(frozen=True, slots=True)
class SecureFolder:
    """A folder written by `qswarm secure init` (see `init_secure`)."""

    path: Path
    swarm: str
    robots: int
    routers: dict[str, str] = field(default_factory=dict)
    hosts: dict[str, tuple[int, ...]] = field(default_factory=dict)
    """Processes of many robots with one identity each: name -> the robots it speaks for."""
    gateways: int = 0
    """Gateway mode's sites with an identity each (`gateway-0` .. `gateway-<K-1>`)."""

    @classmethod
    def open(cls, directory: str | os.PathLike) -> SecureFolder:
        """Read `directory`'s manifest; ConfigError("secure") if it is not a secure folder."""
        path = Path(directory).absolute()
        try:
            manifest = json.loads((path / MANIFEST).read_text())
            return cls(path=path, swarm=str(manifest["swarm"]), robots=int(manifest["robots"]),
                       routers={str(k): str(v) for k, v in manifest["routers"].items()},
                       hosts={str(k): tuple(int(i) for i in v)
                              for k, v in manifest.get("hosts", {}).items()},
                       gateways=int(manifest.get("gateways", 0)))
        except FileNotFoundError:
            raise ConfigError("secure", f"{path} is not a secure folder (no {MANIFEST}; "
                                        "make one with `qswarm secure init`)") from None
        except (ValueError, KeyError, TypeError, AttributeError) as err:
            raise ConfigError("secure", f"{path / MANIFEST} is malformed: {err}") from None

    def node(self, name: str) -> Node:
        """The node `name` of this folder; ConfigError("as") if it has no config here."""
        node = parse_node(name)
        hosts = "".join(f"{h}, " for h in self.hosts)
        gateways = "" if not self.gateways else (
            f"gateway-0 .. gateway-{self.gateways - 1}, " if self.gateways > 1 else "gateway-0, ")
        if not (self.path / f"{name}.json5").is_file():
            raise ConfigError("as", f"{name!r} has no config in {self.path} (its nodes: "
                                    f"{', '.join(self.routers)}, coordinator, channel, robot-1 .. "
                                    f"robot-{self.robots}, {hosts}{gateways}observer)")
        return node

    def host_for(self, ids: tuple[int, ...]) -> str | None:
        """The first host of this folder that may speak for every robot of `ids`, or None."""
        wanted = set(ids)
        for name, own in self.hosts.items():
            if wanted <= set(own):
                return name
        return None

    def session_config(self, name: str, *, swarm: str | None = None,
                       queue_capacity: int | None = None,
                       robots: tuple[int, ...] | None = None) -> SessionConfig:
        """The SessionConfig of node `name`: its own config file, its mode, the PEM
        paths pointed at this folder (so that the folder may move after `secure init`), and
        the frame-tag keys it holds (a host: those of `robots`, default all of its own).

        ConfigError("swarm") if `swarm` is given and is not the folder's swarm.
        """
        node = self.node(name)
        if swarm not in (None, "default", self.swarm):
            raise ConfigError("swarm", f"{swarm!r} is not the swarm of {self.path} "
                                       f"({self.swarm!r})")
        tls = {"root_ca_certificate": self.path / CA_CERT,
               "connect_certificate": self.path / f"{name}.crt",
               "connect_private_key": self.path / f"{name}.key"}
        if node.role == ROUTER:
            tls |= {"listen_certificate": self.path / f"{name}.crt",
                    "listen_private_key": self.path / f"{name}.key"}
        extra = tuple((f"transport/link/tls/{key}", json.dumps(str(path)))
                      for key, path in tls.items())
        options = {} if queue_capacity is None else {"queue_capacity": queue_capacity}
        if node.role == HOST:
            own = self.hosts.get(name, ())
            ids = own if robots is None else robots
            if not set(ids) <= set(own):
                raise ConfigError("ids", f"{name} may not speak for robots "
                                         f"{sorted(set(ids) - set(own))[:5]}")
            options["auth"] = frame_auth(self.path, [name, *(robot_name(i) for i in ids)])
        elif node.role != ROUTER:
            options["auth"] = frame_auth(self.path, [name])
        return SessionConfig(
            swarm=self.swarm, mode="router" if node.role == ROUTER else "client",
            config_file=str(self.path / f"{name}.json5"), extra=extra, **options,
        )
