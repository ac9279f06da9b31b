"""A Zenoh router for swarms (zenoh-python in router mode): what `qswarm router` runs.

Sized for large swarms: shared memory off (its bookkeeping caps a router at about 350
sessions), up to `max_sessions` unicast sessions (default 10 000) and as many pending
handshakes, so that 1 000 client sessions on one router work.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
from collections.abc import Callable

from qswarm_net.swarm._join import join_session
from qswarm_net.transport import SessionConfig

ROUTER_SESSIONS = 10_000


def router_config(config: SessionConfig) -> SessionConfig:
    """`config` as a router's: router mode, shared memory off, session limits raised."""
    extra = dict(config.extra)
    extra.setdefault("transport/unicast/accept_pending", json.dumps(ROUTER_SESSIONS))
    return dataclasses.replace(
        config, mode="router", shared_memory=False,
        max_sessions=max(config.max_sessions, ROUTER_SESSIONS), extra=tuple(extra.items()),
    )


async def run_router(config: SessionConfig, stop: asyncio.Event,
                     on_ready: Callable[[list[str]], None] | None = None) -> None:
    """Route for the swarm until `stop` is set; `on_ready` gets the listening endpoints."""
    async with join_session(router_config(config)) as session:
        if on_ready is not None:
            on_ready(list(session.config.listen_endpoints()))
        await stop.wait()
