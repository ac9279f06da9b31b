"""The one assembly: what a `Mission` makes of its link, its robots, its coordinator and the
description of its run. Both runners (one process, `_local`; processes, `_coordinator` and
`_agents`) build their nodes here and nowhere else, so a robot is the same robot whichever
process hosts it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from protocol import PositionUpdate, StatusUpdate
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._description import RunDescription
from qswarm_net.swarm._mission import Mission
from qswarm_net.swarm._tuning import answer_window, periodic_period

if TYPE_CHECKING:
    from coordinator import CoordinatorConfig
    from qswarm_net.links import LinkProfile
    from qswarm_net.transport import SessionConfig
    from robot_agent import AgentConfig

__all__ = [
    "COORDINATOR_ID",
    "MISSION_ID",
    "RobotAssembly",
    "backhaul_link",
    "check_robot_constructors",
    "coordinator_config",
    "gateway_configs",
    "mission_link",
    "ring_neighbours",
    "run_description",
    "same_radio",
    "sized_session",
    "swarm_ids",
    "swarm_sources",
]

COORDINATOR_ID = 0
MISSION_ID = 1


def ring_neighbours(robot_id: int, ids: Sequence[int], k: int) -> tuple[int, ...]:
    """The `k` radio neighbours of `robot_id`: the nearest ids on a ring of `ids`.

    Everyone is a neighbour of everyone when the swarm has at most k + 1 robots. A fixed
    k-regular ring keeps the neighbour traffic at N*k frames and is connected, so that
    consensus over it converges. O(k) when `ids` is a `range` (the launcher's swarm of
    consecutive ids), so that starting N agents costs O(N k), not O(N^2).
    """
    ordered = ids if isinstance(ids, range) and ids.step == 1 else sorted(ids)
    n = len(ordered)
    if n - (robot_id in ordered) <= k:
        return tuple(i for i in ordered if i != robot_id)
    pos = ordered.index(robot_id)
    chosen = []
    for step in range(1, k // 2 + 1):
        chosen.append(ordered[(pos + step) % n])
        chosen.append(ordered[(pos - step) % n])
    if k % 2:
        chosen.append(ordered[(pos + k // 2 + 1) % n])
    return tuple(dict.fromkeys(chosen))


def mission_link(mission: Mission) -> LinkProfile:
    """The mission's link profile, with its time scale and seed."""
    from qswarm_net.links import profile, with_options

    return with_options(profile(mission.link), time_scale=mission.time_scale, seed=mission.seed)


def swarm_ids(mission: Mission, hosted: Sequence[int] = ()) -> Sequence[int]:
    """Every robot id of the swarm: 1..robots and any `hosted` id beyond (a late joiner).

    Consecutive ids are a `range`, so that `ring_neighbours` is O(k) per robot."""
    every = set(range(1, mission.robots + 1)) | set(hosted)
    if max(every) == len(every):
        return range(1, len(every) + 1)
    return sorted(every)


def swarm_sources(mission: Mission) -> int:
    """The senders a receiver of `mission` may hear: every robot, for its reports and for
    everyone's task bids, and room beside (the coordinator, the gateways, late joiners)."""
    return 2 * mission.robots + 64 + 2 * mission.gateways


def sized_session(config: SessionConfig, mission: Mission) -> SessionConfig:
    """`config` with room for the senders of `mission` (`swarm_sources`) in its receivers'
    freshness and loss tables, if it has less."""
    import dataclasses

    need = swarm_sources(mission)
    if config.max_sources >= need:
        return config
    return dataclasses.replace(config, max_sources=need)


def coordinator_config(mission: Mission, *, expected_robots: int | None = None,
                       batched_intake: bool = True, complete_repeats: int = 0,
                       host_slack: bool = True, shared_channel: bool = False
                       ) -> CoordinatorConfig:
    """The coordinator of `mission`, waiting for `expected_robots` (default: all of them).

    `batched_intake` False for robots on the coordinator's own session; `complete_repeats`
    for robots in other processes, which wait for MissionComplete; `host_slack` False where
    every node shares the coordinator's model clock (one session on a model-clock loop:
    the host's time is not modelled time, so a round waits for its deadline alone);
    `shared_channel` for a coordinator on a swarm's channel service, whose wait past the
    deadline is `SHARED_SLACK_S` of modelled time. `max_members` is sized from the swarm
    (`DEFAULT_MAX_MEMBERS`). The mission's `[coordinator]` table wins over all of these."""
    from coordinator import CoordinatorConfig
    from qswarm_net.swarm._plugins import strategy_of

    strategy, params = strategy_of(mission.strategy, dict(mission.strategy_params))
    return CoordinatorConfig(
        strategy=strategy,
        params=params,
        iterations=mission.iterations,
        tolerance=mission.tolerance,
        stop_on=mission.stop_on,
        encoding=mission.encoding,
        target=mission.target_xy,
        arena=mission.arena,
        broadcast=mission.broadcast,
        expected_robots=mission.robots if expected_robots is None else expected_robots,
        join_timeout_s=mission.join_timeout,
        step_s=mission.step,
        paced=mission.pace,
        mission_id=MISSION_ID,
        complete_repeats=complete_repeats,
        batched_intake=batched_intake,
        gateways=mission.gateways,
        **({"max_members": max(DEFAULT_MAX_MEMBERS, 2 * mission.robots)}
           | _slack(mission, host_slack=host_slack, shared_channel=shared_channel)
           | dict(mission.coordinator)),
    )


DEFAULT_MAX_MEMBERS = 65_535
"""The coordinator's member slots for a swarm of up to half as many robots; a larger
swarm's coordinator has room for as many late joiners as it has robots."""

SHARED_SLACK_S = 0.03
"""Modelled seconds a round on a shared channel waits past its deadline for the hops of
its last reports (grant, put, router: the coordinator's own wait began a lag late, after
its updates' grants): the model's wait, so the real one shrinks with the time scale."""


def _slack(mission: Mission, *, host_slack: bool, shared_channel: bool) -> dict[str, float]:
    """The coordinator's host slack (wall seconds past a round's deadline), when it is not
    the config's default."""
    import dataclasses

    from coordinator import CoordinatorConfig

    if not host_slack:
        return {"slack_s": 0.0, "slack_per_robot_s": 0.0}
    if shared_channel:
        scale = mission_link(mission).time_scale  # the profile's, when the mission sets none
        per_robot = next(f.default for f in dataclasses.fields(CoordinatorConfig)
                         if f.name == "slack_per_robot_s")
        return {"slack_s": SHARED_SLACK_S / scale, "slack_per_robot_s": per_robot / scale}
    return {}


BACKHAUL_SEED = 0x6261636B
"""Mixed into the mission's seed for the backhaul's draws, so that a gateway's radio and
its backhaul (one node id) draw from streams of their own."""


def backhaul_link(mission: Mission) -> LinkProfile:
    """The link behind the gateways (the mission's `backhaul` table: `link`), on the radio
    link's time scale (one modelled clock) and a seed of its own; the mission's link
    itself (`mission_link`) when the table names the robots' own profile: the gateways
    then relay over the robots' radio, on its medium (`same_radio`). Raises ConfigError
    ("backhaul.link") for a profile that does not load."""
    from qswarm_net.links import profile, with_options

    radio = mission_link(mission)
    try:
        chosen = with_options(profile(mission.backhaul_profile), time_scale=radio.time_scale,
                              seed=radio.seed)
    except ConfigError as err:
        raise ConfigError("backhaul.link", err.reason) from None
    if chosen == radio:
        return radio
    return with_options(chosen, seed=mission.seed ^ BACKHAUL_SEED)


def same_radio(link: LinkProfile, backhaul: LinkProfile) -> bool:
    """Whether the gateways' backhaul is the robots' radio itself (`backhaul_link`): one bus
    a gateway, and the coordinator's partials on its radio bus."""
    return backhaul == link


def gateway_configs(mission: Mission, link: LinkProfile, backhaul: LinkProfile, *,
                    host_slack: bool = True, shared_channel: bool = False) -> list[Any]:
    """The `GatewayConfig` of each of the mission's gateways (none without `gateways`): its
    site, the mission's geometry, the coordinator's sighting threshold, and how long a
    round waits for its site's reports: the coordinator's round deadline less the
    partials' leg on `backhaul` (`coordinator.frames.gateway_timing`), and the slack the
    coordinator waits past it (`host_slack`, `shared_channel` as `coordinator_config`'s);
    on the ideal radio, where nothing is lost, the coordinator's stall wait, counted from
    the round's last report (`quiet`)."""
    from coordinator import DEADLINE_MARGIN, GatewayConfig, gateway_timing, target_state
    from protocol import Encoding

    if not mission.gateways:
        return []
    config = coordinator_config(mission, host_slack=host_slack, shared_channel=shared_channel)
    times = {"wait_s": config.stall_s, "quiet": True}
    if not link.is_ideal:
        encoding = Encoding.from_label(mission.encoding)
        timing = gateway_timing(link, backhaul, mission.robots, mission.gateways,
                                encoding=encoding,
                                target_psi=target_state(mission.encoding, mission.target_xy,
                                                        mission.arena))
        real = link.modelled_to_real
        spread = answer_window(link, robots=mission.robots)  # the robots' report spread
        times = {"wait_s": real(timing.collect) + config.slack_s,
                 "heard_s": real(timing.downlink),
                 "first_s": real(DEADLINE_MARGIN * (timing.downlink + timing.report) + spread)}
    return [GatewayConfig(site=site, sites=mission.gateways, encoding=mission.encoding,
                          arena=mission.arena, target=mission.target_xy,
                          sighting=config.sighting, max_members=config.max_members,
                          robots=mission.robots, **times)
            for site in range(mission.gateways)]


class RobotAssembly:
    """The robots of `mission` on `link`: what is the same for all of them, worked out once
    (periods tuned to the link and the swarm's size, the strategy's motion gains, the robot
    classes of the mission's `robot` entries), `config(robot_id)` and `build(robot_id, bus)`
    for each. `ids` is every id of the swarm (`swarm_ids`); `classes` ({id: Robot subclass})
    override the mission's entries (a test's own classes, in one process). Raises
    ConfigError for an entry whose class does not load."""

    def __init__(self, mission: Mission, link: LinkProfile, ids: Sequence[int], *,
                 classes: Mapping[int, type] | None = None) -> None:
        from qswarm_net.swarm._plugins import robot_classes, strategy_of, strategy_robot

        self.mission = mission
        self.ids = ids
        self._entries = robot_classes(mission.robot)
        self._classes = dict(classes or {})
        size = len(ids)
        strategy, params = strategy_of(mission.strategy, dict(mission.strategy_params))
        self._under = strategy_robot(type(params))  # the strategy's own robots, if any
        motion = params.motion
        agent = dict(mission.agent)
        self._common: dict[str, Any] = {
            **agent,
            "encoding": mission.encoding,
            "arena": mission.arena,  # start: drawn by the agent from (seed, robot id) alone
            "strategy": strategy,  # a plug-in's robots follow its base's motion rule
            "beta": motion.beta,
            "attraction": motion.attraction,
            "report": params.REPORT,
            "status_period_s": periodic_period(
                link, agent.get("status_period_s", 1.0), StatusUpdate, robots=size),
            "position_period_s": periodic_period(
                link, agent.get("position_period_s", 1.0), PositionUpdate, robots=size),
            "report_spread_s": answer_window(link, robots=size),
            "seed": mission.seed,
            "step_s": mission.step,
            "paced": mission.pace,
        }

    def config(self, robot_id: int) -> AgentConfig:
        """Robot `robot_id`'s settings: its ring neighbours, and its initial state if the
        mission gives one."""
        from robot_agent import AgentConfig

        states = self.mission.initial_states
        state = None
        if states is not None and 1 <= robot_id <= len(states):
            state = tuple(complex(re, im) for re, im in states[robot_id - 1])
        return AgentConfig(
            robot_id=robot_id,
            neighbours=ring_neighbours(robot_id, self.ids, self.mission.neighbours),
            initial_state=state,
            **self._common,
        )

    def robot_class(self, robot_id: int) -> type:
        """The class robot `robot_id` runs: a test's own, else the last mission entry that
        names it (or names every robot), else the reference robot; over the strategy's own
        robot class (`ROBOT`) if it has one, hosted on the runtime."""
        from qswarm_net.swarm._plugins import hosted_robot
        from robot_agent import RobotAgent

        cls = self._classes.get(robot_id)
        if cls is None:
            cls = next((c for ids, c in reversed(self._entries)
                        if ids is None or robot_id in ids), RobotAgent)
        return hosted_robot(cls, self._under)

    def build(self, robot_id: int, bus: Any) -> Any:
        """Robot `robot_id` on `bus` (whose node id it is). Raises ConfigError("robot", ...)
        naming the robot and the class when a user's class fails to construct (before the
        mission starts: the command exits 2)."""
        from qswarm_net.errors import ConfigError
        from robot_agent import RobotAgent

        cls, config = self.robot_class(robot_id), self.config(robot_id)
        if cls is RobotAgent:
            return cls(bus, config)
        try:
            return cls(bus, config)
        except Exception as err:
            raise ConfigError("robot", f"robot {robot_id}: {cls.__qualname__}() failed: "
                                       f"{type(err).__name__}: {err}") from err


def run_description(mission: Mission, link: LinkProfile, *, topology: str,
                    endpoints: Sequence[str]) -> RunDescription:
    """What the run was asked to do: the mission, its link's name and time scale as
    resolved, how its nodes were put on sessions and where the swarm listens."""
    return RunDescription(mission=mission, link=link.name, time_scale=link.time_scale,
                          topology=topology, endpoints=tuple(endpoints))


async def check_robot_constructors(mission: Mission) -> None:
    """Construct, once, each robot class the mission's `robot` entries name, for one of the
    robots it is for, on a bus of a private session that joins no swarm: so that `launch`
    refuses a class whose constructor fails before any process starts (ConfigError, exit 2),
    as `run` does. Nothing of the robot runs."""
    from qswarm_net.transport import SessionConfig, open_session

    if not mission.robot:
        return
    link = mission_link(mission)
    robots = RobotAssembly(mission, link, swarm_ids(mission))
    chosen: dict[type, int] = {}
    for robot_id in robots.ids:
        chosen.setdefault(robots.robot_class(robot_id), robot_id)
    private = SessionConfig(swarm=f"{mission.swarm[:40]}-check", mode="peer")
    async with open_session(private) as session:
        for robot_id in chosen.values():
            bus = session.open_bus(robot_id, link=link, role=None, announce=False)
            try:
                robots.build(robot_id, bus)
            finally:
                await bus.aclose()
