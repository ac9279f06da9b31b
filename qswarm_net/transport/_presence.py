"""Asking Zenoh which liveliness tokens are alive now (a query, not a subscription)."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from qswarm_net.transport._session import SwarmSession

__all__ = ["live_tokens"]


async def live_tokens(session: SwarmSession, keyexpr: str, *, timeout: float = 1.0) -> list[str]:
    """The keys of the liveliness tokens matching `keyexpr` alive now, this session's own
    included. Zenoh answers once every reachable node has; `timeout` bounds the wait (s)."""
    import zenoh

    loop = asyncio.get_running_loop()
    done = loop.create_future()
    found: list[str] = []

    def on_reply(reply: Any) -> None:
        ok = reply.ok
        if ok is not None:
            loop.call_soon_threadsafe(found.append, str(ok.key_expr))

    def on_done() -> None:
        loop.call_soon_threadsafe(lambda: done.done() or done.set_result(None))

    session.zenoh.liveliness().get(
        keyexpr, zenoh.handlers.Callback(on_reply, on_done, indirect=False), timeout=timeout
    )
    await asyncio.wait_for(done, timeout + 1.0)
    await asyncio.sleep(0)  # let replies scheduled before `done` land
    return sorted(set(found))
