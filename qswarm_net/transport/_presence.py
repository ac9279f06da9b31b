"""Asking Zenoh which liveliness tokens are alive now (a query, not a subscription): the one
liveliness query of the project, and the questions built on it (which robots, whether a
coordinator). `SwarmSession.membership` and `SwarmSession.coordinator_alive` watch the same
tokens instead, for a caller that asks often."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from protocol import ProtocolError, keys

if TYPE_CHECKING:
    from qswarm_net.transport._session import SwarmSession

__all__ = ["alive_robots", "coordinator_alive", "live_swarms", "live_tokens",
           "query_live_swarms", "query_live_tokens"]


def _query(zsession: Any, keyexpr: str, timeout: float, on_key: Callable[[str], None],
           on_done: Callable[[], None]) -> None:
    """The liveliness query: `on_key` for each live token's key, then `on_done`, both on
    Zenoh's threads."""
    import zenoh

    def on_reply(reply: Any) -> None:
        ok = reply.ok
        if ok is not None and ok.kind == zenoh.SampleKind.PUT:
            on_key(str(ok.key_expr))

    zsession.liveliness().get(
        keyexpr, zenoh.handlers.Callback(on_reply, on_done, indirect=False), timeout=timeout)


def query_live_tokens(zsession: Any, keyexpr: str, *, timeout: float = 1.0) -> list[str]:
    """The keys of the liveliness tokens matching `keyexpr` alive now, sorted, this
    session's own included; blocks until every reachable node has answered or `timeout`
    (s) has passed. `zsession` is a `zenoh.Session`; from the event loop use `live_tokens`."""
    found: set[str] = set()
    done = threading.Event()
    _query(zsession, keyexpr, timeout, found.add, done.set)
    done.wait(timeout + 1.0)
    return sorted(found)


async def live_tokens(session: SwarmSession, keyexpr: str, *, timeout: float = 1.0) -> list[str]:
    """`query_live_tokens` on `session`, awaited without blocking the event loop (nor
    starting a thread)."""
    loop = asyncio.get_running_loop()
    done = loop.create_future()
    found: set[str] = set()

    def on_key(key: str) -> None:
        loop.call_soon_threadsafe(found.add, key)

    def on_done() -> None:
        loop.call_soon_threadsafe(lambda: done.done() or done.set_result(None))

    _query(session.zenoh, keyexpr, timeout, on_key, on_done)
    await asyncio.wait_for(done, timeout + 1.0)
    await asyncio.sleep(0)  # let replies scheduled before `done` land
    return sorted(found)


async def alive_robots(session: SwarmSession, *, timeout: float = 1.0) -> set[int]:
    """Ids of the swarm's robots whose liveliness tokens are alive now."""
    out = set()
    for key in await live_tokens(session, keys.alive_pattern(session.swarm), timeout=timeout):
        try:
            parsed = keys.parse_key(key)
        except ProtocolError:
            continue
        if parsed.family == keys.ALIVE and key != keys.alive_coordinator_key(parsed.swarm):
            assert parsed.node is not None
            out.add(parsed.node)
    return out


async def coordinator_alive(session: SwarmSession, *, timeout: float = 1.0) -> bool:
    """Whether a coordinator's token is alive in the swarm now (this session's own
    included): the question to ask once, before announcing a coordinator."""
    key = keys.alive_coordinator_key(session.swarm)
    return bool(await live_tokens(session, key, timeout=timeout))


def _swarms(token_keys: list[str]) -> list[str]:
    return sorted({name for key in token_keys if (name := keys.swarm_of(key)) is not None})


def query_live_swarms(zsession: Any, *, timeout: float = 1.0) -> list[str]:
    """The names of the swarms with a liveliness token alive now (`qswarm/*/alive/**`),
    sorted; blocking, as `query_live_tokens`."""
    return _swarms(query_live_tokens(zsession, keys.any_alive_pattern(), timeout=timeout))


async def live_swarms(session: SwarmSession, *, timeout: float = 1.0) -> list[str]:
    """`query_live_swarms` on `session`, awaited."""
    return _swarms(await live_tokens(session, keys.any_alive_pattern(), timeout=timeout))
