"""Many robots in one process, on one Zenoh session: what `qswarm agents` runs.

The process reads the mission the coordinator announces before any of its robots
announces itself, refuses a mission whose link, time scale, strategy, encoding or seed
differs from its own mission and robot ids that are already alive, then builds its robots
from the announced mission (the assembly) and runs them until MissionComplete. Each robot's
start state and random streams derive from (seed, robot id) alone, so a robot behaves the
same whichever process hosts it. A queryable on `qswarm/<s>/host/<name>` gives the robots'
last reports, so that a coordinator that replaces a dead one learns the round the swarm is
in. The process notes what its robots have spent on the air each time it hears a round's
RoundSummary (`AirLog`), so that the launch can count every node's air round by round.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgpack
import numpy as np

from protocol import Family, RobotMode, RoundSummary, keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._air import AirLog
from qswarm_net.swarm._announcement import Announcement
from qswarm_net.swarm._assembly import RobotAssembly, mission_link, sized_session, swarm_ids
from qswarm_net.swarm._errors import JoinError
from qswarm_net.swarm._join import join_session, wait_for_mission
from qswarm_net.swarm._mission import Mission
from qswarm_net.swarm._result import robot_failures
from qswarm_net.swarm._stats import process_stats
from qswarm_net.transport import SessionConfig, alive_robots

OBSERVER_ID = 2**32 - 1
HOST_TASK = 0
"""The key of the robots host's task among the robots' (no robot has id 0)."""
"""The node id of the process's own listener (it sends nothing, declares no token)."""

SNAPSHOT_PERIOD_S = 0.05
"""Wall seconds between refreshes of the host queryable's snapshot (when a report changed)."""

NO_REPORTS = msgpack.packb({"robots": []})


@dataclass(frozen=True, slots=True)
class AgentsConfig:
    """The robots `ids` of one process, and the mission they expect.

    `mission` holds what this process must agree on with the coordinator's (link, time
    scale, strategy, encoding, seed) and the swarm name and join timeout; the robots are
    built from the mission the coordinator announces. `name` is the host's key chunk
    (default `agents-<pid>`). `robot_session`, when given, is the session config of each
    robot (a secure swarm: one session and identity a robot); `session` is then the first
    robot's.
    """

    ids: tuple[int, ...]
    session: SessionConfig
    mission: Mission = field(default_factory=Mission)
    name: str | None = None
    robot_session: Callable[[int], SessionConfig] | None = None

    def __post_init__(self) -> None:
        if not self.ids:
            raise ConfigError("ids", "no robot id given")

    @property
    def join_timeout_s(self) -> float:
        return self.mission.join_timeout


@dataclass(slots=True)
class AgentsReport:
    """What the process's robots did: counters summed over them, and traffic counters."""

    ids: tuple[int, ...]
    mission: Announcement | None
    completed: int
    counters: Counter = field(default_factory=Counter)
    stats: dict = field(default_factory=dict)
    failures: list[dict] = field(default_factory=list)
    air: AirLog = field(default_factory=AirLog)

    def as_dict(self) -> dict:
        from qswarm_net.provenance import provenance
        from qswarm_net.swarm._result import SCHEMA_VERSION, message_counters, rejected_input

        stats = self.stats
        return {
            "schema": SCHEMA_VERSION,
            "provenance": provenance(),
            "role": "agents",
            "robots": list(self.ids),
            "completed": self.completed,
            "mission": None if self.mission is None else {
                "link": self.mission.link, "time_scale": self.mission.time_scale,
                "strategy": self.mission.mission.strategy,
                "encoding": self.mission.mission.encoding,
                "robots": self.mission.mission.robots,
            },
            "counters": dict(sorted(self.counters.items())),
            "robot_failures": self.failures,
            "messages": message_counters(stats) if stats else {},
            "rejected_input": rejected_input(stats.get("rejected", {}), {}, [self.counters]),
            "latency_ms": stats.get("latency_ms", {}),
            "latency_histograms": stats.get("latency_histograms", {}),
            "link_stats": stats.get("link", {}),
            "air_by_round": self.air.as_dict(),
        }


class AgentsHost:
    """The robots of one process while they run (built by `run_agents`)."""

    def __init__(self, config: AgentsConfig, session: Any, announced: Announcement,
                 *, sessions: dict[int, Any] | None = None) -> None:
        from qswarm_net.links import Medium

        self.config = config
        self.session = session
        self.sessions: dict[int, Any] = {} if sessions is None else sessions
        """A session per robot (secure swarms); empty: every robot on `session`."""
        self.announced = announced
        self.mission = announced.mission
        # this host's own profile (a link file lies on this host), the swarm's everything else
        self.link = mission_link(announced.mission.replace(link=config.mission.link))
        self.medium = None if self.link.is_ideal else Medium(self.link, seed=self.link.seed)
        self.agents: dict[int, Any] = {}
        self.buses: dict[int, Any] = {}
        self.tasks: dict[int, asyncio.Task] = {}
        self._snapshot = NO_REPORTS
        self._own: dict[int, bytes] = {}
        self._each: list[tuple[str, bytes]] = []
        self._signature: tuple = ()
        self.air = AirLog()
        self._observer: Any = None
        self.robots_host: Any = None
        """The `RobotsHost` of this process's reference robots (`build`), or None."""
        self._host_bus: Any = None

    async def join_channel(self) -> None:
        """Send every robot's frames through the swarm's channel service: one client per
        session (in a secure swarm each robot's under its node name, or the host's under
        its own: `host-K`, for its robots)."""
        from qswarm_net.swarm._join import join_channel

        timeout = self.config.join_timeout_s
        if self.sessions:
            for robot_id, session in self.sessions.items():
                await join_channel(session, self.link, client=keys.robot_name(robot_id),
                                   timeout=timeout)
        else:
            name = self.config.name or f"agents-{os.getpid()}"
            if self.session.commons.auth is None:
                name = f"{name[:56]}-{secrets.token_hex(3)}"
            await join_channel(self.session, self.link, client=name, timeout=timeout)
        self.medium = None  # the buses take their session's channel

    def check(self) -> None:
        """Raise MissionMismatchError if the mission's settings differ from this process's."""
        mine = self.config.mission
        own = mission_link(mine)
        self.announced.check(link=own.name, time_scale=own.time_scale, strategy=mine.strategy,
                             encoding=mine.encoding, seed=mine.seed)

    def build(self) -> None:
        mission = self.mission
        if self.config.mission.robot:  # this host's own robot classes win for its robots
            mission = mission.replace(robot=self.config.mission.robot)
        robots = RobotAssembly(mission, self.link, swarm_ids(mission, self.config.ids))
        hosted = self._hosted(robots)
        chosen = set(hosted)
        for robot_id in self.config.ids:
            if robot_id in chosen:
                continue
            session = self.sessions.get(robot_id, self.session)
            bus = session.open_bus(robot_id, link=self.link, medium=self.medium,
                                   role="robot", announce=False)
            self.buses[robot_id] = bus
            self.agents[robot_id] = robots.build(robot_id, bus)
        if hosted:
            from robot_agent import RobotsHost

            buses = [self.session.open_bus(i, link=self.link, medium=self.medium, role="robot",
                                           announce=False) for i in hosted]
            self._host_bus = self.session.open_bus(hosted[0], link=self.link,
                                                   medium=self.medium, role=None,
                                                   announce=False)
            host = self.robots_host = RobotsHost(buses, [robots.config(i) for i in hosted],
                                                 listen=self._host_bus)
            for robot_id, bus in zip(hosted, buses, strict=True):
                self.buses[robot_id] = bus
                self.agents[robot_id] = host.robots[robot_id]

    def _hosted(self, robots: RobotAssembly) -> list[int]:
        """The robots of this process that the robots host steps together: the reference
        robots, on one session (a secure swarm's robots each have their own), on a link the
        host models (`robot_agent.hostable`), without a shared channel."""
        from robot_agent import RobotAgent, hostable

        if self.sessions or self.mission.channel == "shared" or not self.config.ids:
            return []
        if not hostable(robots.config(self.config.ids[0]), self.link):
            return []
        return [i for i in self.config.ids if robots.robot_class(i) is RobotAgent]

    async def start(self) -> None:
        """Start every robot; each announces itself once it listens."""
        host = self.robots_host
        for robot_id, agent in self.agents.items():
            if host is None or robot_id not in host.robots:
                self.tasks[robot_id] = asyncio.create_task(agent.run(),
                                                           name=keys.robot_name(robot_id))
        if host is not None:
            self.tasks[HOST_TASK] = asyncio.create_task(host.run(), name="robots-host")
        started = asyncio.gather(*(a.started.wait() for a in self.agents.values()))
        await asyncio.wait([started, *self.tasks.values()], return_when=asyncio.FIRST_COMPLETED)
        if not started.done():
            started.cancel()
            await asyncio.gather(started, return_exceptions=True)
        for task in self.tasks.values():
            if task.done() and task.exception() is not None:
                raise task.exception()  # type: ignore[misc]
        self._refresh()
        self._listen_to_rounds()
        if self.sessions:  # each robot answers for itself alone, under its own name
            for robot_id, session in self.sessions.items():
                session.declare_queryable(keys.host_key(session.swarm, keys.robot_name(robot_id)),
                                          lambda robot_id=robot_id: self.provide_own(robot_id))
            return
        name = self.config.name or f"agents-{os.getpid()}"
        provide = self.provide if self.session.commons.auth is None else self.provide_each
        self.session.declare_queryable(keys.host_key(self.session.swarm, name), provide)

    def _listen_to_rounds(self) -> None:
        """Note the robots' air at each round's RoundSummary (an ideal listener of its own:
        it hears every summary put on Zenoh, whatever the robots' links lose)."""
        swarm = self.session.swarm
        self._observer = self.session.open_bus(OBSERVER_ID, role=None)
        self._observer.subscribe(keys.robot_key(swarm, Family.QUANTUM, 0), self._on_summary,
                                 kinds=(RoundSummary,))

    def _on_summary(self, env: Any, key: str) -> None:
        stats = [bus.link_stats for bus in self.buses.values()]
        self.air.note(env.message.round, sum(s.bytes_sent for s in stats),
                      sum(s.airtime_s for s in stats))

    def _refresh(self) -> None:
        """Rebuild the host snapshot on the loop when a robot's report round changed."""
        signature = tuple(a.report_round for a in self.agents.values())
        if signature == self._signature:
            return
        self._signature = signature
        robots = []
        for robot_id, agent in self.agents.items():
            if agent.report_round < 0:
                continue
            psi = np.asarray(agent.psi)
            x, y = agent.position
            robots.append({
                "id": robot_id, "round": agent.report_round, "applied": agent.last_round,
                "encoding": self.mission.encoding, "re": psi.real.tolist(),
                "im": psi.imag.tolist(), "x": x, "y": y, "proximity": float(agent.proximity),
            })
        self._snapshot = msgpack.packb({"robots": robots})
        if self.sessions or self.session.commons.auth is not None:
            swarm = self.session.swarm
            self._own = {r["id"]: msgpack.packb({"robots": [r]}) for r in robots}
            self._each = [(keys.host_key(swarm, keys.robot_name(i)), payload)
                          for i, payload in self._own.items()]

    def provide(self) -> bytes:
        """The last snapshot (runs on a Zenoh thread: reads one reference)."""
        return self._snapshot

    def provide_each(self) -> list[tuple[str, bytes]]:
        """A secure host's answer: one reply a robot, on `host/robot-<id>`, each tagged by
        that robot's own key (on a Zenoh thread, as `provide`)."""
        return self._each

    def provide_own(self, robot_id: int) -> bytes:
        """Robot `robot_id`'s part of the last snapshot (on a Zenoh thread, as `provide`)."""
        return self._own.get(robot_id, NO_REPORTS)

    async def run(self) -> None:
        """Until every robot has finished (MissionComplete), refreshing the snapshot.

        When the coordinator has gone after some of these robots heard it complete the
        mission, the others lost its last word: they end too (`end_stragglers`). Raises
        JoinError when the coordinator has been gone for `join_timeout_s` with robots still
        waiting and none of them done (a coordinator that is not coming back).
        """
        loop = asyncio.get_running_loop()
        session = self.session
        gone_since: float | None = None if session.coordinator_alive else loop.time()
        pending = set(self.tasks.values())
        while pending:
            done, pending = await asyncio.wait(pending, timeout=SNAPSHOT_PERIOD_S)
            for task in done:
                if not task.cancelled() and task.exception() is not None:
                    raise task.exception()  # type: ignore[misc]
            self._refresh()
            if session.coordinator_alive:
                gone_since = None
                continue
            if gone_since is None:
                gone_since = loop.time()
            if pending and self.end_stragglers():
                continue
            if pending and loop.time() - gone_since > self.config.join_timeout_s:
                raise JoinError(
                    f"the coordinator left and none came back within "
                    f"{self.config.join_timeout_s:g} s; {len(pending)} of "
                    f"{len(self.tasks)} robots had not finished")

    def end_stragglers(self) -> int:
        """End the robots still running if another robot here completed the mission: the
        coordinator says MissionComplete last, so once it has gone nobody will say it to
        those that lost it. Returns how many were ended."""
        from protocol import RobotMode

        mission_id = self.announced.mission_id
        if not any(a.mode is RobotMode.DONE and a.mission_id in (None, mission_id)
                   for a in self.agents.values()):
            return 0
        return sum(agent.end_mission(mission_id) for agent in self.agents.values())

    def report(self) -> AgentsReport:
        counters: Counter = Counter()
        for agent in self.agents.values():
            counters.update(agent.counters)
        host = self.robots_host
        done = sum(1 for i, t in self.tasks.items()
                   if t.done() and not t.cancelled() and i != HOST_TASK)
        if host is not None:
            done += sum(1 for a in host.robots.values() if a.mode is RobotMode.DONE)
        return AgentsReport(ids=self.config.ids, mission=self.announced, completed=done,
                            counters=counters, failures=robot_failures(self.agents.values()),
                            stats=process_stats([*self.buses.values(), *(
                                [] if self._host_bus is None else [self._host_bus])],
                                                [self.session, *self.sessions.values()]),
                            air=self.air)

    async def aclose(self) -> None:
        for task in self.tasks.values():
            task.cancel()
        await asyncio.gather(*self.tasks.values(), return_exceptions=True)
        for bus in self.buses.values():
            await bus.aclose()
        if self._host_bus is not None:
            await self._host_bus.aclose()
        if self._observer is not None:
            await self._observer.aclose()


async def run_agents(config: AgentsConfig, *, ready: asyncio.Event | None = None,
                     host_out: list | None = None) -> AgentsReport:
    """Join the swarm, check the mission, run the robots to MissionComplete.

    Raises JoinError (no connection, no mission in time), MissionMismatchError (flags
    differ), ConfigError (a robot id already alive). `host_out` receives the AgentsHost
    (so that an interrupted caller can still report).
    """
    async with contextlib.AsyncExitStack() as stack:
        session = await stack.enter_async_context(join_session(
            sized_session(config.session, config.mission)))
        announced = await wait_for_mission(session, timeout=config.join_timeout_s)
        sessions: dict[int, Any] = {}
        host = AgentsHost(config, session, announced, sessions=sessions)
        if host_out is not None:
            host_out.append(host)
        host.check()
        taken = sorted(set(config.ids) & await alive_robots(session))
        if taken:
            raise ConfigError("ids", f"robot {taken[0]} is already alive in swarm "
                                     f"{session.swarm!r} ({len(taken)} of these ids are)")
        if config.robot_session is not None:
            sessions[config.ids[0]] = session
            for robot_id in config.ids[1:]:
                sessions[robot_id] = await stack.enter_async_context(
                    join_session(config.robot_session(robot_id)))
        if host.mission.channel == "shared":
            await host.join_channel()
        host.build()
        try:
            await host.start()
            if ready is not None:
                ready.set()
            await host.run()
            return host.report()
        finally:
            await host.aclose()
