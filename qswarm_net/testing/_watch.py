"""`python -m qswarm_net.testing._watch ENDPOINT SWARM ROUND TIMEOUT [MEMBERS]`: wait until
the coordinator of SWARM (reached through ENDPOINT) has finished ROUND (and, given MEMBERS
such as `1,2`, has exactly those members); print its state as JSON and exit 0, or exit 1
after TIMEOUT seconds. Runs where the test process cannot reach, e.g.
inside a network namespace."""

from __future__ import annotations

import asyncio
import json
import sys

from qswarm_net.errors import ExitCode


async def _watch(endpoint: str, swarm: str, k: int, timeout: float,
                 members: list[int] | None = None) -> ExitCode:
    import msgpack

    from protocol import keys
    from qswarm_net.transport import SessionConfig, open_session

    config = SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))
    last = None
    try:
        async with asyncio.timeout(timeout), open_session(config) as session:
            while True:
                for payload in await session.get(keys.state_key(swarm), timeout=1.0):
                    last = msgpack.unpackb(payload)
                    last.pop("rho_swarm", None)
                    if last["round"] >= k and (members is None or last["members"] == members):
                        print(json.dumps(last), flush=True)
                        return ExitCode.OK
                await asyncio.sleep(0.05)
    except TimeoutError:
        print(json.dumps({"timeout": timeout, "last": last}), flush=True)
        return ExitCode.FAILURE


if __name__ == "__main__":  # pragma: no cover - a helper process
    endpoint, swarm, k, timeout = sys.argv[1:5]
    wanted = [int(i) for i in sys.argv[5].split(",") if i] if len(sys.argv) > 5 else None
    sys.exit(asyncio.run(_watch(endpoint, swarm, int(k), float(timeout), wanted)))
