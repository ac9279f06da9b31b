"""The one-process runner: a coordinator and N robot agents in one process, on one Zenoh
session or a client session each (what `qswarm run`, the experiment harness and the test
toolkit start). Its nodes come from the assembly (`_assembly`)."""

from __future__ import annotations

import asyncio
import dataclasses
import os
import time
from collections.abc import AsyncIterator, Callable, Mapping
from contextlib import AsyncExitStack, asynccontextmanager
from typing import TYPE_CHECKING, Any

from protocol import keys
from qswarm_net.errors import ConfigError, TransportError
from qswarm_net.swarm._announcement import declare_announcement
from qswarm_net.swarm._assembly import (
    COORDINATOR_ID,
    RobotAssembly,
    backhaul_link,
    coordinator_config,
    mission_link,
    run_description,
    same_radio,
    sized_session,
    swarm_ids,
)
from qswarm_net.swarm._description import RunDescription
from qswarm_net.swarm._gateway import HostedGateways
from qswarm_net.swarm._mission import Mission
from qswarm_net.swarm._result import (
    SwarmResult,
    build_result,
    membership,
    message_counters,
    rejected_input,
    robot_failures,
)
from qswarm_net.transport import (
    Bus,
    BusStats,
    SessionConfig,
    SwarmSession,
    embedded_config,
    open_session,
)

if TYPE_CHECKING:
    from coordinator import CoordinatorResult

TOPOLOGIES = ("one-session", "clients")
"""How the one-process runner puts its nodes on Zenoh sessions: every node on one session
(the cheapest, docs/performance.md), or a client session per node of one router session, as
separate hosts would have."""


class Swarm:
    """A running swarm: its coordinator, its agents and the sessions they speak on.

    Built by `open_swarm`; `run()` waits for the coordinator to finish and returns the
    result. `kill(id)` crashes an agent (no goodbye: its bus closes, its token goes);
    `add_agent()` starts a late joiner.
    """

    def __init__(self, mission: Mission, stack: AsyncExitStack, hub: SwarmSession, *,
                 topology: str = "one-session", robot: Mapping[int, type] | None = None
                 ) -> None:
        from qswarm_net.links import Medium

        self.mission = mission
        self.topology = topology
        self._stack = stack
        self.hub = hub
        self.swarm = hub.swarm
        self.link = mission_link(mission)
        self._robots: RobotAssembly | None = None
        self._robot_classes = dict(robot or {})
        self.medium = None if self.link.is_ideal else Medium(self.link, seed=self.link.seed)
        self.backhaul = backhaul_link(mission)
        """The link between the gateways and the coordinator (gateway mode)."""
        self.backhaul_medium = (None if self.backhaul.is_ideal
                                or same_radio(self.link, self.backhaul)
                                else Medium(self.backhaul, seed=self.backhaul.seed))
        self.agents: dict[int, Any] = {}
        self.coordinator: Any = None
        self._agent_buses: dict[int, Bus] = {}
        self._agent_tasks: dict[int, asyncio.Task] = {}
        self._agent_sessions: dict[int, SwarmSession] = {}
        self._closed_stats: list[BusStats] = []
        self._closed_link_stats: list[tuple[int, Any]] = []  # (node id, its LinkStats)
        self._closed_counters: list[Any] = []  # the counters of agents that were killed
        self._closed_agents: list[Any] = []
        self._killed_buses: list[Bus] = []  # their link counters stay in the air's count
        self._coordinator_bus: Bus | None = None
        self._backhaul_bus: Bus | None = None  # the coordinator's end of the backhaul
        # robots on the coordinator's own session, on its model clock: no host slack
        from qswarm_net.links import VirtualClockLoop

        self._host_slack = not (topology == "one-session" and isinstance(
            asyncio.get_running_loop(), VirtualClockLoop))
        self._gateways = HostedGateways(mission, self.link, medium=self.medium,
                                        backhaul=self.backhaul,
                                        backhaul_medium=self.backhaul_medium,
                                        host_slack=self._host_slack)
        self._coordinator_task: asyncio.Task | None = None
        self._host: Any = None  # the robots host of the reference robots (`add_robots`)
        self._host_task: asyncio.Task | None = None
        self._host_bus: Bus | None = None
        self._next_id = 1
        self._background: set[asyncio.Future] = set()
        self.recorder: Any = None
        self.started_wall = time.perf_counter()

    # -- building -------------------------------------------------------------------------

    async def _session_for_node(self) -> SwarmSession:
        """The shared hub, or a client session of the hub for the `clients` topology."""
        if self.topology == "one-session":
            return self.hub
        endpoints = self.hub.config.listen_endpoints()
        if not endpoints:
            raise ConfigError("topology", "'clients' needs a listening hub session")
        client = SessionConfig(
            swarm=self.swarm, mode="client", connect=endpoints[:1], queue_capacity=4096
        )
        return await self._stack.enter_async_context(open_session(client))

    def _bus(self, session: SwarmSession, node_id: int, role: str) -> Bus:
        # A robot announces itself (liveliness) only once it has subscribed, so that the
        # coordinator, which starts the mission when the robots are there, is never heard
        # before the robot listens; the coordinator once no other is alive on the swarm.
        return session.open_bus(
            node_id, link=self.link, medium=self.medium, role=role, announce=False
        )

    async def start_coordinator(self, *, run: bool = True) -> None:
        """Make the coordinator and declare it (ConfigError if another coordinator is alive
        on the swarm); with `run`, start its mission too (`run_coordinator`)."""
        from coordinator import Coordinator

        session = await self._session_for_node()
        bus = self._bus(session, COORDINATOR_ID, "coordinator")
        # robots on the coordinator's own session: no intake thread to hand off to; and on
        # a model clock, no host slack (nothing reaches the coordinator behind the clock)
        one_session = self.topology == "one-session"
        backhaul = None
        if self.mission.gateways and not same_radio(self.link, self.backhaul):
            # the partials come in over the backhaul
            backhaul = self._backhaul_bus = session.open_bus(
                COORDINATOR_ID, link=self.backhaul, medium=self.backhaul_medium, role=None,
                announce=False)
        self.coordinator = Coordinator(bus, coordinator_config(
            self.mission, batched_intake=not one_session, host_slack=self._host_slack),
            backhaul=backhaul)
        self.coordinator.air = self.air  # every node's bytes and airtime, in each round
        self._coordinator_bus = bus
        await self.coordinator.announce()  # refuses a swarm another coordinator runs
        # the mission's parameters, as the coordinator process announces them, for a
        # recorder or observer of another process
        declare_announcement(bus, self.mission, self.link)
        if run:
            await self.run_coordinator()

    @property
    def gateways(self) -> list[Any]:
        """The mission's gateways (`coordinator.Gateway`), one a site."""
        return self._gateways.gateways

    async def start_gateways(self) -> None:
        """Start the mission's gateways (`gateways`) on the hub; returns once they listen."""
        await self._gateways.start(self.hub)

    async def run_coordinator(self) -> None:
        """Start the coordinator's mission; returns once it listens to the reports."""
        task = self._coordinator_task = asyncio.create_task(self.coordinator.run(),
                                                            name="coordinator")
        listening = asyncio.ensure_future(self.coordinator.listening.wait())
        await asyncio.wait([listening, task], return_when=asyncio.FIRST_COMPLETED)
        if not listening.done():
            listening.cancel()
            await task  # run() ended before it subscribed: raise its error

    async def add_agent(self) -> Any:
        """Start one more robot agent (a late joiner when the run is under way)."""
        robot_id = self._next_id
        self._next_id += 1
        self._assemble([robot_id])
        return await self._start_agent(robot_id)

    def _assemble(self, ids: list[int]) -> RobotAssembly:
        # the whole swarm's ring (1..robots and any late joiner), not those started so far:
        # a robot's neighbours are the same whichever process hosts it (qswarm agents)
        if self._robots is None or max(ids) > len(self._robots.ids):
            self._robots = RobotAssembly(self.mission, self.link,
                                         swarm_ids(self.mission, ids),
                                         classes=self._robot_classes)
        return self._robots

    async def add_robots(self, count: int, *, host: bool = True) -> None:
        """Start `count` robots: the reference robots together on one `RobotsHost` (with
        `host`, on the `ideal` link and one session: `robot_agent.hostable`), every other
        robot (a class of its own, or not hostable) stepped alone on its `RobotAgent`."""
        from robot_agent import RobotAgent, RobotsHost, hostable

        ids = list(range(self._next_id, self._next_id + count))
        self._next_id += count
        if not ids:
            return
        robots = self._assemble(ids)
        configs = {}
        if host and self.topology == "one-session" and self._host is None:
            configs = {i: robots.config(i) for i in ids if robots.robot_class(i) is RobotAgent}
        hosted = [i for i, config in configs.items() if hostable(config, self.link)]
        chosen = set(hosted)
        for robot_id in ids:
            if robot_id not in chosen:
                await self._start_agent(robot_id)
        if not hosted:
            return
        buses = [self._bus(self.hub, i, "robot") for i in hosted]
        listen = self.hub.open_bus(hosted[0], link=self.link, medium=self.medium, role=None,
                                   announce=False)
        self._host_bus = listen
        host = self._host = RobotsHost(buses, [configs[i] for i in hosted], listen=listen)
        task = self._host_task = asyncio.create_task(host.run(), name="robots-host")
        for robot_id, bus in zip(hosted, buses, strict=True):
            self.agents[robot_id] = host.robots[robot_id]
            self._agent_buses[robot_id] = bus
            self._agent_sessions[robot_id] = self.hub
        started = asyncio.ensure_future(host.started.wait())
        await asyncio.wait([started, task], return_when=asyncio.FIRST_COMPLETED)
        if not started.done():
            started.cancel()
            await task  # run() ended before it started: raise its error

    async def _start_agent(self, robot_id: int) -> Any:
        """Robot `robot_id` on a `RobotAgent` (or its own class) of its own."""
        session = await self._session_for_node()
        bus = self._bus(session, robot_id, "robot")
        agent = self._robots.build(robot_id, bus)
        self.agents[robot_id] = agent
        self._agent_buses[robot_id] = bus
        self._agent_sessions[robot_id] = session
        task = asyncio.create_task(agent.run(), name=keys.robot_name(robot_id))
        self._agent_tasks[robot_id] = task
        started = asyncio.ensure_future(agent.started.wait())
        await asyncio.wait([started, task], return_when=asyncio.FIRST_COMPLETED)
        if not started.done():
            started.cancel()
            await task  # run() ended before it started: raise its error
        bus.announce()
        return agent

    # -- running --------------------------------------------------------------------------

    async def run(self, *, on_round: Callable[[dict], None] | None = None) -> SwarmResult:
        """Wait for the coordinator to finish (tolerance or iteration limit)."""
        if self._coordinator_task is None:
            raise TransportError("the swarm has no coordinator")
        if on_round is not None:
            self.coordinator.on_round = on_round
        from qswarm_net.swarm._host import measure_from_now

        measure_from_now()  # the host's set-up is not the mission's pace
        result = await self._coordinator_task
        return self.result(result)

    def kill(self, robot_id: int, *, lease_s: float = 0.0) -> None:
        """Crash an agent: it stops at once, without any goodbye message.

        Its liveliness token goes `lease_s` wall seconds later: 0 is a process crash on
        one host (Zenoh withdraws the token within milliseconds); a positive lease is a
        robot that died out of reach, which the coordinator first sees as missing reports
        and only drops from the members when the lease expires.
        """
        task = self._agent_tasks.pop(robot_id, None)
        if task is None and self._host is not None and robot_id in self._host.robots \
                and robot_id in self._agent_buses:
            self._host.kill(robot_id)
            task = asyncio.ensure_future(asyncio.sleep(0))
        if task is None:
            raise ConfigError(
                "robot_id", f"no running agent {robot_id}; running: {sorted(self._agent_tasks)}"
            )
        task.cancel()
        bus = self._agent_buses.pop(robot_id)
        self._killed_buses.append(bus)
        agent = self.agents.pop(robot_id, None)
        if agent is not None:
            self._closed_counters.append(agent.counters)
            self._closed_agents.append(agent)

        async def expire() -> None:
            try:
                await asyncio.gather(task, return_exceptions=True)
                if lease_s > 0:
                    await asyncio.sleep(lease_s)
            finally:
                self._closed_stats.append(bus.stats)
                self._closed_link_stats.append((bus.node_id, bus.link_stats))
                await bus.aclose()

        self._background.add(asyncio.ensure_future(expire()))

    def air(self) -> tuple[int, float]:
        """(bytes, airtime s) every node of the swarm has spent on the radio so far, killed
        robots included (not the backhaul's): what each round's record keeps (one sum over
        the nodes a round)."""
        radio = [*self._agent_buses.values(), *self._gateways.radio_buses, *self._killed_buses]
        if self._coordinator_bus is not None:
            radio.append(self._coordinator_bus)
        stats = [bus.link_stats for bus in radio]
        return sum(s.bytes_sent for s in stats), sum(s.airtime_s for s in stats)

    def buses(self) -> list[Bus]:
        """Every node's buses: the robots', the gateways' (radio and backhaul) and the
        coordinator's."""
        out = list(self._agent_buses.values()) + self._gateways.buses
        buses = (self._host_bus, self._coordinator_bus, self._backhaul_bus)
        out += [b for b in buses if b is not None]
        return out

    def stats(self) -> dict:
        """Messages sent/delivered/rejected/dropped and per-family latency, swarm-wide."""
        from qswarm_net.links import LinkStats

        buses = self.buses()
        merged = BusStats.merged([bus.stats for bus in buses] + self._closed_stats)
        links = LinkStats.merged([bus.link_stats for bus in buses]
                                 + [stats for _, stats in self._closed_link_stats])
        links.with_media([self.medium, self.backhaul_medium])  # the media's, counted once
        merged.dropped.update({cause: n for cause, n in links.drops.items() if n})
        bridge = self.hub.bridge_dropped + sum(
            s.bridge_dropped for s in set(self._agent_sessions.values()) if s is not self.hub
        )
        if bridge:
            merged.dropped["bridge_full"] += bridge
        out = merged.as_dict()
        out["link"] = links.as_dict()
        coordinator = self.coordinator.counters if self.coordinator is not None else {}
        robots = [agent.counters for agent in self.agents.values()] + self._closed_counters
        out["rejected_input"] = rejected_input(merged.rejected, coordinator, robots)
        out["robot_failures"] = robot_failures([*self.agents.values(), *self._closed_agents])
        out["membership"] = membership(coordinator)
        return out

    def link_drops(self) -> dict[str, str]:
        """The frames each node's link dropped, by cause, as the `qswarm.link_drops` record
        of a recording: node id -> JSON `{cause: count}` (non-zero causes; nodes with none
        left out)."""
        import json

        out: dict[str, str] = {}
        nodes = [(bus.node_id, bus.link_stats) for bus in self.buses()]
        for node, stats in nodes + self._closed_link_stats:
            drops = {cause: n for cause, n in stats.drops.items() if n}
            if drops:
                mine = json.loads(out.get(str(node), "{}"))
                for cause, n in drops.items():
                    mine[cause] = mine.get(cause, 0) + n
                out[str(node)] = json.dumps(mine, sort_keys=True)
        return out

    def messages(self) -> dict:
        """The `messages`, `rejected_input`, `membership` and `latency_ms` blocks of `qswarm
        run --json`, so far."""
        stats = self.stats()
        return {"messages": message_counters(stats), "rejected_input": stats["rejected_input"],
                "membership": stats["membership"], "latency_ms": stats["latency_ms"]}

    def description(self) -> RunDescription:
        """What this run was asked to do, as plain data."""
        config = self.hub.config
        return run_description(self.mission, self.link, topology=self.topology,
                               endpoints=config.listen_endpoints() or config.connect_endpoints())

    def metadata(self) -> dict[str, str]:
        """The run's configuration as strings (an MCAP metadata record)."""
        from qswarm_net import __version__

        return self.description().as_metadata(version=__version__)

    def partial_result(self) -> SwarmResult:
        """The result of the rounds run so far (after an interruption)."""
        return self.result(self.coordinator.result_so_far())

    def result(self, coordinator_result: CoordinatorResult) -> SwarmResult:
        """The run's result, with `coordinator_result` and the statistics so far."""
        from qswarm_net.swarm._host import loop_lateness

        wall = time.perf_counter() - self.started_wall
        late, behind = loop_lateness()
        return build_result(self.description(), coordinator_result, self.stats(), wall_s=wall,
                            time_scale=self.link.time_scale, late_frames=late, behind_s=behind)

    async def aclose(self) -> None:
        tasks = [t for t in [self._coordinator_task, self._host_task,
                             *self._agent_tasks.values()] if t is not None]
        tasks += list(self._background)
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        gateway_buses = set(map(id, self._gateways.buses))
        await self._gateways.aclose()
        for bus in self.buses():
            if id(bus) not in gateway_buses:
                await bus.aclose()


@asynccontextmanager
async def open_swarm(
    mission: Mission,
    *,
    session: SessionConfig | None = None,
    topology: str = "one-session",
    robot: Mapping[int, type] | None = None,
    record: str | os.PathLike | None = None,
    record_overwrite: bool = False,
    host: bool = True,
) -> AsyncIterator[Swarm]:
    """Start `mission.robots` agents, then a coordinator; tear everything down on exit.

    `session` is the Zenoh configuration of the session that listens (None: the embedded
    default, tcp/127.0.0.1:7447 or the next free port); `topology` one of `TOPOLOGIES`;
    `robot` ({id: Robot subclass}) the robot classes of some ids, over the mission's own
    `robot` entries (classes of a test, which a mission file cannot name).
    `record` names an MCAP file: the recorder starts on the hub session before any node,
    so the recording holds the whole run, and is finished after the last node is closed
    (`swarm.recorder` while running). `host` False steps every robot on a `RobotAgent` of
    its own, as the per-robot reference (else the reference robots share a `RobotsHost`
    where they can, `Swarm.add_robots`). Raises ConfigError for a mission this runner cannot
    run (a shared channel is the processes runner's), or for a loop whose clock runs
    ahead of the wall clock (a bare `VirtualClockLoop`: the join's waits, which are wall
    time, would time out at once; the model clock is `model_clock_loop`).
    """
    from qswarm_net.links import HorizonClockLoop, VirtualClockLoop

    loop = asyncio.get_running_loop()
    if isinstance(loop, VirtualClockLoop) and not isinstance(loop, HorizonClockLoop):
        raise ConfigError("loop", "a swarm cannot run on a bare VirtualClockLoop: robots join "
                                  "through Zenoh in wall time, which its clock would jump "
                                  "over; run it on qswarm_net.links.model_clock_loop "
                                  "(qswarm_clock(\"model\") in a test)")
    if topology not in TOPOLOGIES:
        raise ConfigError("topology", f"{topology!r}; allowed: {', '.join(TOPOLOGIES)}")
    if mission.channel != "local":
        raise ConfigError("channel", "one process models its one radio channel itself; "
                                     "'shared' is for a swarm over processes (qswarm launch)")
    session_config = session or embedded_config(swarm=mission.swarm)
    if session_config.swarm != mission.swarm:
        session_config = dataclasses.replace(session_config, swarm=mission.swarm)
    if topology == "clients" and session_config.mode == "peer":
        session_config = dataclasses.replace(session_config, mode="router")
    session_config = sized_session(session_config, mission)
    async with AsyncExitStack() as stack:
        hub = await stack.enter_async_context(open_session(session_config))
        swarm = Swarm(mission, stack, hub, topology=topology, robot=robot)
        if record is not None:
            from qswarm_net.recording import start_recorder

            swarm.recorder = await start_recorder(
                hub, record, metadata=swarm.metadata(), overwrite=record_overwrite
            )
            stack.push_async_callback(swarm.recorder.aclose)

            async def note_drops() -> None:  # once every node is closed: the final counts
                from qswarm_net.recording import LINK_DROPS_METADATA_NAME

                swarm.recorder.add_metadata(LINK_DROPS_METADATA_NAME, swarm.link_drops())

            stack.push_async_callback(note_drops)
        stack.push_async_callback(swarm.aclose)
        # The coordinator is declared first (a swarm that has one already is refused before
        # any agent of ours joins it) but runs last: its join timeout is then about joining,
        # not about creating the agents (10 000 of them take longer than the default 30 s);
        # the robots have subscribed and announced, so it finds them all at once.
        await swarm.start_coordinator(run=False)
        await swarm.start_gateways()
        await swarm.add_robots(mission.robots, host=host)
        await swarm.run_coordinator()
        yield swarm


async def run_swarm(
    mission: Mission, *, on_round: Callable[[dict], None] | None = None, **options: Any
) -> SwarmResult:
    """Run a swarm to the end and return its result (`options` as `open_swarm`'s)."""
    async with open_swarm(mission, **options) as swarm:
        return await swarm.run(on_round=on_round)
