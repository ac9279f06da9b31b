"""Session limits: one `qswarm router` process serves 300 client sessions (configured for
10 000: shared memory off, max_sessions and accept_pending raised)."""

from __future__ import annotations

import asyncio
import contextlib
import json

import pytest

from qswarm_net.swarm import ROUTER_SESSIONS, router_config
from qswarm_net.transport import SessionConfig

CLIENTS = 300


def test_the_router_is_configured_for_a_thousand_sessions_and_more():
    config = router_config(SessionConfig(listen=("tcp/127.0.0.1:7447",)))
    assert config.mode == "router" and not config.shared_memory
    assert config.max_sessions >= 1000 and ROUTER_SESSIONS >= 1000
    assert json.loads(dict(config.extra)["transport/unicast/accept_pending"]) >= 1000
    zconf = json.loads(config.to_zenoh().get_json("transport/unicast"))
    assert zconf["max_sessions"] >= 1000 and zconf["accept_pending"] >= 1000


@pytest.mark.asyncio
async def test_three_hundred_client_sessions_on_one_router(process_swarm):
    import resource

    from protocol import keys
    from qswarm_net.transport import alive_robots, open_session

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    need = 4 * CLIENTS + 256  # ~2 fds per client session here, and the suite's own
    if soft < need:
        if hard != resource.RLIM_INFINITY and hard < need:
            pytest.skip(f"the file descriptor limit {hard} is below {need}")
        resource.setrlimit(resource.RLIMIT_NOFILE, (need, hard))
    procs = await process_swarm()
    await procs.start_router()
    async with contextlib.AsyncExitStack() as stack:
        sessions, tokens = [], []
        for robot_id in range(1, CLIENTS + 1):
            config = SessionConfig(swarm=procs.swarm, mode="client", connect=(procs.router,),
                                   queue_capacity=64)
            session = await stack.enter_async_context(open_session(config))
            tokens.append(session.declare_token(keys.alive_robot_key(procs.swarm, robot_id)))
            sessions.append(session)
        # every token reaches the router in its own time: ask until all are there
        wanted, alive = set(range(1, CLIENTS + 1)), set()
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(60.0):
                while alive != wanted:
                    alive = await alive_robots(sessions[0], timeout=2.0)
        assert alive == wanted, sorted(wanted - alive)[:10]
