"""Gateway mode under `launch`: one `qswarm gateway --site K` process a site, started
after the coordinator and before the agents (the coordinator waits for every site's
gateway), and started again when it crashes, while restarts are left, on the same site:
its robots are missing for the rounds it is away and counted again once it is back."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["gateway_restarts_key", "restart_gateways", "start_gateway"]


def _restarts_key(site: int) -> str:
    return f"gateway-{site}"


async def start_gateway(run: Any, site: int) -> Any:
    """Start site `site`'s gateway process for the launch `run`; its `Child`. A restart is
    named `gateway-<site>-<n>`, its log and JSON beside the first one's."""
    cfg = run.cfg
    n = run.restarts.get(_restarts_key(site), 0)
    name = _restarts_key(site) if n == 0 else f"{_restarts_key(site)}-{n + 1}"
    out = cfg.log_dir / f"{name}.json"
    out.unlink(missing_ok=True)
    args = ["gateway", *run.connect, "--site", str(site), "--file", str(cfg.mission_file),
            "--json", str(out)]
    return await run.supervisor.start("gateway", name, args, json=out)


def gateway_restarts_key(run: Any, child: Any) -> str | None:
    """The key of `run.restarts` that counts the restarts of gateway `child`'s site; None
    for a child that is not a gateway."""
    if child.role != "gateway":
        return None
    site = next((s for s, c in run.gateways.items() if c is child), None)
    return None if site is None else _restarts_key(site)


async def restart_gateways(run: Any, say: Callable[[str], None]) -> bool:
    """Start again every gateway of `run` that crashed (`run.may_restart`); True if any
    was. A gateway that ended on its own (the mission complete) stays ended."""
    restarted = False
    for site, child in list(run.gateways.items()):
        if child.exit_code is None or not run.may_restart(child):
            continue
        key = _restarts_key(site)
        run.restarts[key] = run.restarts.get(key, 0) + 1
        say(f"restarting the gateway of site {site}: its robots are missing until it is back")
        run.gateways[site] = await start_gateway(run, site)
        run.write_listing()
        restarted = True
    return restarted
