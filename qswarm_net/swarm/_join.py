"""Joining a swarm from a process of its own: the session, the mission, who is alive."""

from __future__ import annotations

import asyncio
import contextlib
import socket
from collections.abc import AsyncIterator
from typing import TYPE_CHECKING, Any

from protocol import keys
from qswarm_net.errors import ConfigError, TransportError
from qswarm_net.swarm._announcement import Announcement
from qswarm_net.swarm._errors import JoinError
from qswarm_net.transport import SessionConfig, SwarmSession, open_session

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile


def check_listen_ports(config: SessionConfig) -> None:
    """Raise ConfigError("listen") if a TCP port given to listen on is taken.

    Zenoh would refuse too, but with its own source path in the message; this names the
    flag and the endpoint.
    """
    for endpoint in config.listen:
        proto, _, rest = endpoint.partition("/")
        if proto not in ("tcp", "tls"):
            continue
        host, _, port_text = rest.rpartition(":")
        host = host.strip("[]")
        try:
            port = int(port_text.split("#")[0])
        except ValueError:
            raise ConfigError("listen", f"{endpoint!r} has no port number") from None
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind((host, port))
            except OSError as err:
                raise ConfigError(
                    "listen", f"cannot listen on {endpoint}: {err.strerror} (port {port} is "
                              "busy or not allowed; give another with -l)"
                ) from None


@contextlib.asynccontextmanager
async def joining(context: Any, where: str) -> AsyncIterator[Any]:
    """Enter the async context manager `context` (one that opens sessions), turning a
    TransportError while it opens into JoinError (exit code 3)."""
    try:
        value = await context.__aenter__()
    except TransportError as err:
        raise JoinError(f"could not connect to {where}: {_short(err)}") from err
    try:
        yield value
    except BaseException as err:
        if not await context.__aexit__(type(err), err, err.__traceback__):
            raise
    else:
        await context.__aexit__(None, None, None)


def join_session(config: SessionConfig) -> contextlib.AbstractAsyncContextManager[SwarmSession]:
    """`open_session`, with a busy --listen port as ConfigError and a failure to connect as
    JoinError (exit code 3)."""
    check_listen_ports(config)
    where = (", ".join(config.connect_endpoints() or config.listen_endpoints())
             or "the configured endpoints")
    return joining(open_session(config), where)


def _short(err: BaseException) -> str:
    """Zenoh's message without its Rust source path."""
    text = str(err)
    cut = text.find(" at /")
    return text[:cut] if cut > 0 else text


async def wait_for_mission(session: SwarmSession, *, timeout: float) -> Announcement:
    """The mission the coordinator announces; JoinError if none answers within `timeout`."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    key = keys.mission_key(session.swarm)
    while True:
        left = deadline - loop.time()
        if left <= 0:
            raise JoinError(f"no coordinator announced a mission on {key} within {timeout:g} s")
        for payload in await session.get(key, timeout=min(1.0, max(left, 0.05))):
            try:
                return Announcement.from_json(payload)
            except ValueError:
                continue
        # a query with no queryable returns at once: pace the retries by a short wait
        await asyncio.sleep(min(0.05, max(deadline - loop.time(), 0.0)))


async def join_channel(session: SwarmSession, link: LinkProfile, *, client: str,
                       timeout: float) -> None:
    """Send the frames of `session`'s nodes through the swarm's channel service (`qswarm
    channel`) from now on. The link's ideal profile has no channel: nothing changes.

    Raises ChannelTimeoutError (exit code 3) if no service answers within `timeout`,
    ChannelError (exit code 2) if it models another link.
    """
    from qswarm_net.transport import connect_channel

    if link.is_ideal or session.commons.channel is not None:
        return
    session.commons.channel = await connect_channel(session, link, client=client,
                                                   timeout=timeout)
