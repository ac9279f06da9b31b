"""The mission's gateways (`gateways`): hosted on a session of the one-process runner (`run`
on its hub), or one a process (`qswarm gateway --site K`, which `launch` starts); and the
coordinator process's wait for them before it starts a mission."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from protocol import MissionComplete, keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._assembly import (
    COORDINATOR_ID,
    backhaul_link,
    gateway_configs,
    mission_link,
    same_radio,
    sized_session,
)
from qswarm_net.swarm._errors import JoinError
from qswarm_net.swarm._join import join_channel, join_session, wait_for_mission
from qswarm_net.swarm._mission import Mission
from qswarm_net.transport import SessionConfig

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, Medium
    from qswarm_net.transport import SwarmSession

__all__ = ["HostedGateways", "check_site", "run_gateway", "wait_for_gateways"]


class HostedGateways:
    """The gateways of `mission` on `session`, each with a bus on the radio `link` (its
    site's reports; `medium` the robots' one) and one on the `backhaul` (its partials;
    `backhaul_medium`, default a medium of the backhaul's own, not a shared channel);
    `start()` returns once they listen, and `aclose()` stops them and closes their buses.
    `host_slack` and `shared_channel` as `gateway_configs`'."""

    def __init__(self, mission: Mission, link: LinkProfile, *, medium: Medium | None = None,
                 backhaul: LinkProfile | None = None, backhaul_medium: Medium | None = None,
                 host_slack: bool = True, shared_channel: bool = False) -> None:
        self.mission = mission
        self.link = link
        self.medium = medium
        self.backhaul = backhaul if backhaul is not None else backhaul_link(mission)
        self.backhaul_medium = backhaul_medium
        self._host_slack = host_slack
        self._shared_channel = shared_channel
        self.gateways: list[Any] = []
        self.radio_buses: list[Any] = []
        """The gateways' buses on the radio (what counts as the swarm's airtime)."""
        self._behind: list[Any] = []  # their buses on the backhaul, when it is not the radio
        self._tasks: list[asyncio.Task] = []

    @property
    def buses(self) -> list[Any]:
        """Every bus of the gateways: on the radio, then on the backhaul."""
        return self.radio_buses + self._behind

    async def start(self, session: Any, sites: tuple[int, ...] | None = None) -> None:
        """Start the gateways of `sites` (default: every site) on `session`."""
        from coordinator import Gateway, gateway_id

        if (self.backhaul_medium is None and not self.backhaul.is_ideal
                and not same_radio(self.link, self.backhaul)):
            from qswarm_net.links import Medium

            self.backhaul_medium = Medium(self.backhaul, seed=self.backhaul.seed)
        configs = gateway_configs(self.mission, self.link, self.backhaul,
                                  host_slack=self._host_slack,
                                  shared_channel=self._shared_channel)
        for config in configs:
            if sites is not None and config.site not in sites:
                continue
            node = gateway_id(config.site)
            bus = session.open_bus(node, link=self.link, medium=self.medium, role=None,
                                   announce=False)
            behind = bus  # a backhaul of the robots' radio: the gateway relays on it
            if not same_radio(self.link, self.backhaul):
                behind = session.open_bus(node, link=self.backhaul,
                                          medium=self.backhaul_medium, role=None,
                                          announce=False)
                self._behind.append(behind)
            gateway = Gateway(bus, config, backhaul=behind)
            self.gateways.append(gateway)
            self.radio_buses.append(bus)
            self._tasks.append(asyncio.create_task(gateway.run(),
                                                   name=f"gateway-{config.site}"))
            await gateway.listening.wait()

    async def aclose(self) -> None:
        for gateway in self.gateways:
            gateway.stop()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        for bus in self.buses:
            await bus.aclose()


def check_site(mission: Mission, site: int) -> None:
    """ConfigError("site") unless `site` is one of the mission's gateways' sites."""
    if not mission.gateways:
        raise ConfigError("gateways", "the mission has no gateways (give --gateways K)")
    if type(site) is not int or not 0 <= site < mission.gateways:
        raise ConfigError("site", f"{site!r} is not a site of the mission's "
                                  f"{mission.gateways} gateways (0..{mission.gateways - 1})")


async def run_gateway(
    mission: Mission,
    site: int,
    *,
    session: SessionConfig | None = None,
    stop: asyncio.Event | None = None,
    on_ready: Callable[[str], None] | None = None,
) -> dict:
    """Serve site `site` of `mission` in this process until the coordinator says
    MissionComplete or `stop` is set; the gateway's report (its site, the partials it sent
    and the reports it refused, by reason; `rejected`, the frames its buses refused before
    use, `refused_frames`). Its state answers on
    `qswarm/<s>/gateway/<site>`, which the coordinator waits for. Raises ConfigError for a
    site the mission has not, JoinError if it cannot join the swarm."""
    check_site(mission, site)
    session_config = sized_session(session or SessionConfig(swarm=mission.swarm), mission)
    link = mission_link(mission)
    started = time.perf_counter()
    done = asyncio.Event()
    async with contextlib.AsyncExitStack() as stack:
        swarm_session = await stack.enter_async_context(join_session(session_config))
        # the site's members start as the coordinator's robots, not as this flag's count
        announced = await wait_for_mission(swarm_session, timeout=mission.join_timeout)
        mission = mission.replace(robots=announced.mission.robots)
        hosted = HostedGateways(mission, link, shared_channel=mission.channel == "shared")
        if mission.channel == "shared":
            await join_channel(swarm_session, link, client=f"gateway-{site}",
                               timeout=mission.join_timeout)
        await hosted.start(swarm_session, sites=(site,))
        stack.push_async_callback(hosted.aclose)
        gateway = hosted.gateways[0]
        bus = hosted.buses[0]

        def on_global(env: Any, key: str) -> None:
            if env.sender == COORDINATOR_ID and type(env.message) is MissionComplete:
                done.set()

        sub = bus.subscribe(keys.global_key(swarm_session.swarm), on_global,
                            kinds=(MissionComplete,))
        stack.callback(sub.close)
        status = [json.dumps(gateway.status()).encode()]

        def refresh(_round: int) -> None:
            status[0] = json.dumps(gateway.status()).encode()

        gateway.on_partial = refresh
        swarm_session.declare_queryable(keys.gateway_key(swarm_session.swarm, site),
                                        lambda: status[0])
        if on_ready is not None:
            on_ready(f"gateway of site {site} of {mission.gateways} in swarm "
                     f"{swarm_session.swarm}")
        waits = [asyncio.ensure_future(done.wait())]
        if stop is not None:
            waits.append(asyncio.ensure_future(stop.wait()))
        try:
            await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for w in waits:
                w.cancel()
        report = gateway.status()
        report["rejected"] = refused_frames(hosted.buses)
    report.update(role="gateway", complete=done.is_set(),
                  wall_s=time.perf_counter() - started)
    return report


def refused_frames(buses: list[Any]) -> dict[str, int]:
    """The frames the gateway's buses refused before use, by cause (a secure swarm's tag
    checks: `auth_bad_tag`, `auth_replay`, ...), but `auth_no_key`: the reports and
    status of other sites' robots, and the other gateways' partials, which a gateway holds
    no key for and which are not for it."""
    from collections import Counter

    total: Counter[str] = Counter()
    for bus in buses:
        total.update(bus.snapshot().rejected)
    return {cause: n for cause, n in sorted(total.items()) if n and cause != "auth_no_key"}


async def wait_for_gateways(session: SwarmSession, sites: int, *, timeout: float,
                            say: Callable[[str], None] | None = None) -> None:
    """Return once the gateways of all `sites` answer on `qswarm/<s>/gateway/*` (each
    listens by then); JoinError naming the missing sites after `timeout` s."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    pattern = keys.gateway_pattern(session.swarm)
    seen: set[int] = set()
    told = False
    while True:
        for payload in await session.get(pattern, timeout=min(1.0, max(timeout, 0.05))):
            with contextlib.suppress(ValueError, TypeError, KeyError):
                seen.add(int(json.loads(payload)["site"]))
        missing = sorted(set(range(sites)) - seen)
        if not missing:
            return
        if loop.time() > deadline:
            raise JoinError(f"{sites - len(missing)} of {sites} gateways answered within "
                            f"{timeout:g} s (missing sites: "
                            f"{', '.join(map(str, missing[:10]))})")
        if say is not None and not told:
            say(f"waiting for the gateways of sites {', '.join(map(str, missing[:10]))}")
            told = True
        await asyncio.sleep(0.05)
