"""Private endpoints and swarm names: what keeps two swarms of one process apart."""

from __future__ import annotations

import os
import secrets

from protocol.keys import ROOT, swarm_prefix, validate_swarm
from qswarm_net.errors import ConfigError, ProtocolError

LOOPBACK = "127.0.0.1"


def free_endpoint(host: str = LOOPBACK) -> str:
    """A loopback TCP endpoint on a port the OS reports free now, e.g. `tcp/127.0.0.1:40123`.

    The port is the kernel's pick (bind to port 0), so parallel test processes do not race
    for the same one; another process may still take it before Zenoh binds it, which
    `SwarmHandle` answers by retrying on a new port.
    """
    from qswarm_net.transport import free_port

    return f"tcp/{host}:{free_port(0, host)}"


def unique_swarm_name(prefix: str = "test") -> str:
    """A swarm name no other swarm of any process on this host uses: prefix, pid, random.

    Raises ConfigError if `prefix` makes it an invalid name (1 to 64 of A-Z a-z 0-9 _ -).
    """
    name = f"{prefix}-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        return validate_swarm(name)
    except ProtocolError as err:
        raise ConfigError("prefix", err.reason) from err


def swarm_key(swarm: str, key: str) -> str:
    """The full key for `key` in `swarm`: "quantum/3" -> "qswarm/<swarm>/quantum/3".

    A key that already starts with "qswarm/<swarm>/" is returned as it is. Raises
    ConfigError for an empty key, a key with empty chunks or wildcards, or a full key of
    another swarm.
    """
    base = swarm_prefix(swarm)
    if not isinstance(key, str) or not key.strip("/"):
        raise ConfigError("key", f"{key!r} is not a key such as 'quantum/3' or '{base}quantum/3'")
    if key.startswith(f"{ROOT}/"):
        if not key.startswith(base):
            raise ConfigError("key", f"{key!r} is not under this swarm's prefix {base!r}")
        full = key
    else:
        full = base + key.lstrip("/")
    if any(chunk == "" for chunk in full.split("/")):
        raise ConfigError("key", f"{key!r} has an empty chunk")
    if any(c in full for c in "*$?#"):
        raise ConfigError("key", f"{key!r} has a wildcard or reserved character (* $ ? #)")
    return full
