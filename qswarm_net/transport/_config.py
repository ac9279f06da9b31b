"""Session configuration: the embedded default, CLI flags, and the Zenoh config they make."""

from __future__ import annotations

import argparse
import errno
import json
import os
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qswarm_net.checks import check_number, check_one_of, check_whole
from qswarm_net.errors import ConfigError
from qswarm_net.transport._freshness import (
    DEFAULT_AHEAD_S,
    DEFAULT_MAX_AGE_S,
    DEFAULT_MAX_SOURCES,
)

DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{DEFAULT_PORT}"
"""Where `qswarm run` listens by default, and where a command that connects looks first."""
DEFAULT_SWARM = "default"
CONNECT_ENV = "QSWARM_CONNECT"
"""The environment variable naming where a swarm is found: an endpoint, or several
separated by commas (as ROS_DOMAIN_ID names a ROS 2 domain). A flag beats it."""
SWARM_ENV = "QSWARM_SWARM"
"""The environment variable naming the swarm (`--swarm`). A flag beats it."""
MODES = ("peer", "client", "router")


@dataclass(frozen=True, slots=True)
class SessionConfig:
    """How one Zenoh session is opened.

    The defaults are the embedded, single-process setup: a peer that listens on loopback,
    with multicast scouting and shared memory off, so that no router and no config file
    are needed and a second process can join with `--connect`.

    Every receiver refuses frames stamped more than `stamp_ahead_s` ahead of this host's
    clock or more than `stamp_max_age_s` behind it (None: no age limit), and remembers the
    order of at most `max_sources` senders (docs/transport.md, "Bad input").
    `group_subscriptions` serves the exact keys of one family (`.../<family>/<id>`) that
    the nodes of this session listen to in a key group: the session's own frames reach
    them from the put, and a few Zenoh subscribers bring other sessions' frames of the keys
    asked for, which keeps joining cheap for thousands of nodes per session
    (docs/transport.md); False declares one ordinary Zenoh subscriber per key, and every
    frame, the session's own too, comes through Zenoh.
    """

    swarm: str = "default"
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    multicast_scouting: bool = False
    shared_memory: bool = False
    max_sessions: int = 10_000
    queue_capacity: int = 65_536
    stamp_ahead_s: float = DEFAULT_AHEAD_S
    stamp_max_age_s: float | None = DEFAULT_MAX_AGE_S
    max_sources: int = DEFAULT_MAX_SOURCES
    group_subscriptions: bool = True
    extra: tuple[tuple[str, str], ...] = field(default=())  # (json5 key, json5 value)
    auth: Any = field(default=None, compare=False, repr=False)
    """A secure swarm's `FrameAuth` (`qswarm_net.transport._auth`): the keys the session's
    nodes tag their samples with and check others' by; None: no tags."""

    def __post_init__(self) -> None:
        check_one_of("mode", self.mode, MODES)
        for name in ("listen", "connect"):
            for endpoint in getattr(self, name):
                _check_endpoint(name, endpoint)
        check_whole("queue_capacity", self.queue_capacity, 1)
        check_number("stamp_ahead_s", self.stamp_ahead_s, lo=0.0)
        if self.stamp_max_age_s is not None:
            check_number("stamp_max_age_s", self.stamp_max_age_s, lo=0.0, lo_open=True,
                         alternative="None for no age limit")
        check_whole("max_sources", self.max_sources, 1)
        if self.config_file is not None and not Path(self.config_file).is_file():
            raise ConfigError("config", f"no such Zenoh config file: {self.config_file}")

    def listen_endpoints(self) -> tuple[str, ...]:
        """The endpoints the session listens on: the flags', else the config file's."""
        return self.listen or self._file_endpoints("listen")

    def connect_endpoints(self) -> tuple[str, ...]:
        """The endpoints the session connects to: the flags', else the config file's."""
        return self.connect or self._file_endpoints("connect")

    def _file_endpoints(self, which: str) -> tuple[str, ...]:
        # `listen/endpoints` is a list, or a map of lists by mode ({"peer": [...], ...})
        if self.config_file is None:
            return ()
        import zenoh

        try:
            conf = zenoh.Config.from_file(self.config_file)
            value = json.loads(conf.get_json(f"{which}/endpoints"))
        except (zenoh.ZError, ValueError):
            return ()
        if isinstance(value, dict):
            value = value.get(self.mode, [])
        return tuple(str(e) for e in value) if isinstance(value, list) else ()

    def to_zenoh(self):  # -> zenoh.Config
        """The `zenoh.Config` for this session; flags override the config file."""
        import zenoh

        try:
            conf = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
            conf.insert_json5("mode", json.dumps(self.mode))
            if self.listen:
                conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
            if self.connect:
                conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
            conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
            conf.insert_json5("transport/shared_memory/enabled", json.dumps(self.shared_memory))
            conf.insert_json5("transport/unicast/max_sessions", json.dumps(self.max_sessions))
            for key, value in self.extra:
                conf.insert_json5(key, value)
        except zenoh.ZError as err:
            raise ConfigError("config", f"Zenoh rejected the configuration: {err}") from err
        return conf


def _check_endpoint(name: str, endpoint: str) -> None:
    proto, sep, rest = endpoint.partition("/")
    if not sep or not rest or proto not in ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream"):
        raise ConfigError(
            name,
            f"{endpoint!r} is not a Zenoh endpoint like tcp/127.0.0.1:7447 "
            "(protocols: tcp, udp, tls, quic, ws, unixsock-stream)",
        )


def free_port(start: int = DEFAULT_PORT, host: str = "127.0.0.1", tries: int = 200) -> int:
    """The first TCP port at or above `start` that can be bound on `host`; with `start` 0,
    the port the kernel picks (so that parallel processes do not race for the same one).

    The port is free when this returns: another process may still take it before it is
    bound again. Raises ConfigError when none of `tries` ports is free.
    """
    if start == 0:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            sock.bind((host, 0))
            return sock.getsockname()[1]
    for port in range(start, min(start + tries, 65_536)):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            try:
                sock.bind((host, port))
            except OSError as err:
                if err.errno in (errno.EADDRINUSE, errno.EACCES):
                    continue
                raise
            return port
    raise ConfigError("listen", f"no free TCP port on {host} in {start}..{start + tries - 1}")


def embedded_config(*, swarm: str = "default", port: int | None = None) -> SessionConfig:
    """The embedded default: a loopback peer on port 7447, or the next free one."""
    chosen = free_port(DEFAULT_PORT if port is None else port)
    return SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{chosen}",))


def env_endpoints(environ: dict[str, str] | None = None) -> tuple[str, ...]:
    """The endpoints of `QSWARM_CONNECT` (comma-separated; empty when unset or blank).

    Raises ConfigError(QSWARM_CONNECT, ...) for one that is not a Zenoh endpoint."""
    text = (os.environ if environ is None else environ).get(CONNECT_ENV, "")
    endpoints = tuple(part.strip() for part in text.split(",") if part.strip())
    for endpoint in endpoints:
        _check_endpoint(CONNECT_ENV, endpoint)
    return endpoints


def env_swarm(environ: dict[str, str] | None = None) -> str | None:
    """The swarm name of `QSWARM_SWARM`, None when unset or blank (not validated here)."""
    text = (os.environ if environ is None else environ).get(SWARM_ENV, "").strip()
    return text or None


def swarm_from_args(args: argparse.Namespace) -> str:
    """The swarm of a command: `--swarm`, else `QSWARM_SWARM`, else `default`; ConfigError
    names whichever gave a name that is not a swarm name."""
    from protocol.keys import validate_swarm
    from qswarm_net.errors import ProtocolError

    given = getattr(args, "swarm", None)
    name, field = (given, "swarm") if given is not None else (env_swarm(), SWARM_ENV)
    if name is None:
        return DEFAULT_SWARM
    try:
        return validate_swarm(name)
    except ProtocolError as err:
        raise ConfigError(field, err.reason) from err


def add_zenoh_arguments(parser: argparse.ArgumentParser, *, swarm: bool = True) -> None:
    """The Zenoh flags that zenoh's own examples share, for every command that opens a session.

    `swarm` False leaves `--swarm` out, for a command whose mission gives it."""
    group = parser.add_argument_group(
        "zenoh", f"Given neither -e, -l nor -c, the endpoints come from ${CONNECT_ENV} "
                 f"(e.g. {DEFAULT_ENDPOINT}, or several separated by commas), else the "
                 "command's default; docs/live.md, \"Finding a swarm\".")
    group.add_argument("-m", "--mode", choices=MODES, default=None,
                       help="Zenoh session mode (default: peer when listening, client when "
                            "only connecting)")
    group.add_argument("-e", "--connect", action="append", default=[], metavar="ENDPOINT",
                       help=f"endpoint to connect to, e.g. {DEFAULT_ENDPOINT} (repeatable)")
    group.add_argument("-l", "--listen", action="append", default=[], metavar="ENDPOINT",
                       help=f"endpoint to listen on (repeatable; default: {DEFAULT_ENDPOINT} "
                            "or the next free port)")
    group.add_argument("-c", "--config", default=None, metavar="FILE",
                       help="a Zenoh JSON5 config file; the flags above override it")
    if swarm:
        group.add_argument("--swarm", default=None,
                           help=f"swarm name, the key chunk after qswarm/ (default: "
                                f"${SWARM_ENV}, else {DEFAULT_SWARM})")


def endpoints_from_args(args: argparse.Namespace, *, embedded: bool, hub: bool = False
                        ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(listen, connect) of the flags; given neither -l, -e nor -c, of `QSWARM_CONNECT`
    (listened on by a `hub`, the process others join; connected to by any other), else the
    default: an `embedded` command listens on the next free port from 7447, any other
    connects to tcp/127.0.0.1:7447."""
    listen = tuple(args.listen)
    connect = tuple(args.connect)
    if listen or connect or args.config:
        return listen, connect
    env = env_endpoints()
    if env:
        return (env, ()) if hub else ((), env)
    if embedded:
        return (f"tcp/127.0.0.1:{free_port()}",), ()
    return (), (DEFAULT_ENDPOINT,)


def config_from_args(args: argparse.Namespace, *, embedded: bool, hub: bool = False
                     ) -> SessionConfig:
    """A SessionConfig from `add_zenoh_arguments` flags, `QSWARM_CONNECT` and `QSWARM_SWARM`
    (a flag beats the variable, the variable the default: `endpoints_from_args`,
    `swarm_from_args`)."""
    swarm = swarm_from_args(args)
    listen, connect = endpoints_from_args(args, embedded=embedded, hub=hub)
    mode = args.mode or ("client" if connect and not listen else "peer")
    return SessionConfig(
        swarm=swarm, mode=mode, listen=listen, connect=connect, config_file=args.config
    )
