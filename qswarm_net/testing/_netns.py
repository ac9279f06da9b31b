"""Hosts for tests in Linux network namespaces: one namespace per host, each on its own
address of a private subnet, joined by veth pairs to a bridge in a switch namespace.

Nothing is added to the caller's own namespace: the bridge lives in the switch namespace and
the addresses only inside the host namespaces. Names are unique per lab (pid and a random
token), and `close()` deletes every namespace it made (which removes the veths and the
bridge with them), also after a failure.
"""

from __future__ import annotations

import os
import secrets
import shutil
import subprocess
from dataclasses import dataclass

from qswarm_net.errors import ConfigError


class NamespaceUnavailable(RuntimeError):
    """Network namespaces cannot be made here (not root, no `ip`, no kernel support)."""


@dataclass(frozen=True, slots=True)
class Host:
    """One host of a lab: its namespace, its address, its veth end on the switch."""

    name: str
    namespace: str
    address: str
    switch_port: str

    @property
    def prefix(self) -> tuple[str, ...]:
        """The command prefix that runs a program on this host."""
        return ("ip", "netns", "exec", self.namespace)

    def endpoint(self, port: int = 7447) -> str:
        return f"tcp/{self.address}:{port}"


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    if proc.returncode != 0:
        raise NamespaceUnavailable(f"`ip {' '.join(args)}` failed: {proc.stderr.strip()}")


def check_available() -> None:
    """Raise NamespaceUnavailable with the reason when namespaces cannot be made here."""
    if shutil.which("ip") is None:
        raise NamespaceUnavailable("the `ip` command (iproute2) is not installed")
    if os.geteuid() != 0:
        raise NamespaceUnavailable("making network namespaces needs root")
    probe = f"qsprobe{os.getpid() % 100000}{secrets.token_hex(2)}"
    _ip("netns", "add", probe)
    _ip("netns", "del", probe)


class NetworkLab:
    """A switch namespace with a bridge, and hosts added with `add(name)`.

    `subnet` is the first three octets of a private /24 used only inside the lab (default:
    a random one of 10.0.0.0/8).
    """

    def __init__(self, subnet: str | None = None) -> None:
        self.token = f"{os.getpid() % 10000}{secrets.token_hex(2)}"
        self.subnet = subnet or f"10.{secrets.randbelow(200) + 20}.{secrets.randbelow(250)}"
        self.hosts: dict[str, Host] = {}
        self._namespaces: list[str] = []
        self.switch = f"qsw{self.token}"
        self.bridge = "br0"
        try:
            self._add_namespace(self.switch)
            _ip("-n", self.switch, "link", "add", self.bridge, "type", "bridge")
            _ip("-n", self.switch, "link", "set", self.bridge, "up")
        except BaseException:
            self.close()
            raise

    def _add_namespace(self, name: str) -> None:
        _ip("netns", "add", name)
        self._namespaces.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def add(self, name: str) -> Host:
        """A new host namespace on the bridge, with address <subnet>.<n>/24."""
        if name in self.hosts:
            raise ConfigError("host", f"{name!r} exists already")
        n = len(self.hosts) + 1
        namespace = f"qsh{self.token}{n}"
        self._add_namespace(namespace)
        port, inner = f"p{n}", f"v{n}"
        # the veth pair is made inside the switch namespace, one end then moves to the host
        _ip("-n", self.switch, "link", "add", port, "type", "veth", "peer", "name", inner)
        _ip("-n", self.switch, "link", "set", inner, "netns", namespace)
        _ip("-n", self.switch, "link", "set", port, "master", self.bridge)
        _ip("-n", self.switch, "link", "set", port, "up")
        _ip("-n", namespace, "link", "set", inner, "name", "eth0")
        address = f"{self.subnet}.{n}"
        _ip("-n", namespace, "addr", "add", f"{address}/24", "dev", "eth0")
        _ip("-n", namespace, "link", "set", "eth0", "up")
        host = Host(name, namespace, address, port)
        self.hosts[name] = host
        return host

    def cut(self, host: Host) -> None:
        """Take the host's link to the switch down (a partition)."""
        _ip("-n", self.switch, "link", "set", host.switch_port, "down")

    def mend(self, host: Host) -> None:
        """Bring the host's link to the switch up again."""
        _ip("-n", self.switch, "link", "set", host.switch_port, "up")

    def close(self) -> None:
        """Delete every namespace of the lab (idempotent; goes on past failures)."""
        while self._namespaces:
            name = self._namespaces.pop()
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=20)

    def __enter__(self) -> NetworkLab:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
