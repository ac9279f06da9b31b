"""The coordinator's settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from coordinator.admission import DEFAULT_ADMISSION_ROUNDS
from protocol import U32_MAX, Encoding, Role
from qswarm_net.checks import check_number, check_one_of, check_pair, check_whole
from qswarm_net.errors import ConfigError
from qswarm_net.strategies import (
    STRATEGIES,
    PositionParams,
    StrategyParams,
    gamma_rule,
    strategy_params,
)

__all__ = ["ENCODINGS", "STOP_ON", "CoordinatorConfig"]

ENCODINGS = Encoding.labels()
STOP_ON = ("state", "score")
"""What the tolerance stops a mission on: the common score (the position-encoded swarm
state's trace distance, `RoundRecord.position_distance`) or the strategy's own D_k
(`RoundRecord.trace_distance`)."""


@dataclass(frozen=True, slots=True)
class CoordinatorConfig:
    """Everything a `Coordinator` needs besides its bus.

    strategy: "hybrid" (default), "cptp" or "pure-cptp": the robots' motion rule. params:
        that strategy's parameters (None: its defaults, see coordinator.strategies), a
        plug-in's subclass of them, or a strategy without quantum states
        (`qswarm_net.strategies.PositionParams`, whose robots report positions only).
    iterations: most rounds of updates, >= 0; default 30 (rounds 0..30 are measured).
    tolerance: stop once the distance `stop_on` names is below it (in a round with at least
        one fresh report), >= 0; default 1e-3.
    stop_on: "state" (default): the round's D_k (`trace_distance`: psi's for the
        density-matrix strategies, the position-encoded one for the others); "score": the
        common score of every strategy, the position-encoded swarm state's trace distance
        (`position_distance`), on which a comparison of strategies stops.
    encoding: "plane+s" (default), "plane" or "line"; reports of another encoding are ignored.
    target: the mission target (x, y), m, inside the arena; default (8, 8).
    arena: (width, height), m, each > 0; default (10, 10). Positions are divided by it
        to become the unit-square coordinates of the quantum encoding.
    broadcast: one MixingUpdate for all robots (True, default) or one per robot.
    gateways: 0 (default): the coordinator takes every robot's StateReport itself; K > 0:
        gateway mode (docs/distributed.md): K gateways, one a site, send it one
        PartialDensity a round each, it sums them and sends one RoundUpdate (protocol 1.2)
        for the whole swarm. Needs broadcast and a strategy whose gamma is a function of
        (F_i, D_k) (hybrid, cptp, pure-cptp; ConfigError("gateways", ...) otherwise).
    expected_robots: how many robots to wait for before MissionStart, >= 1; default 1.
    join_timeout_s: wall seconds, > 0, default 30: the mission gives up waiting for them
        once none has joined for this long. A mission starts only with every expected
        robot a member: otherwise `run` raises JoinTimeoutError, which says how many
        joined.
    deadline_s: a round's deadline in modelled seconds, > 0; None (default) derives it from
        the link and the swarm size (`round_deadline`).
    slack_s, slack_per_robot_s: wall seconds added to every round's wait for host
        processing (agents in one process share the CPU), >= 0; defaults 0.2 and 0.0005
        (a round of 1 000 agents in one process costs about 170 ms of host time).
    stall_s: on the ideal link, wall seconds a round goes on waiting past that wait for the
        reports that are only late, >= 0 (0: never); default 10. Nothing is lost on the
        ideal link, so a member that reported last round and has not yet this round is
        behind on a busy host, not gone: the round waits for every such member that is
        alive, and closes early only when none of the reports it waits for has come for
        `stall_s` (a process that hangs with its tokens alive). A member whose token goes
        is not waited for; one that missed its last round (it stopped reporting, or never
        started) is waited for only until the deadline and the slack. Other links, and a
        fixed `deadline_s`, keep their deadline: a report past it counts as late there.
    complete_repeats: how many more times MissionComplete is said at the end, a round's
        wait for one robot apart, while robots are still members, 0..100; default 0. A
        robot that lost the single copy on a lossy link runs on: in one process the swarm
        ends with the coordinator all the same, but a process of agents waits for its
        robots (`qswarm coordinator` sets 3). Never on the ideal link, which loses nothing.
    mission_id: 0..2**32-1; default 1.
    tasks: task positions (x, y), m, announced at mission start with ids 1, 2, ...
    leader: a robot id that gets Role.LEADER at mission start; None (default) for none.
    roles: more (robot_id, Role) assignments sent at mission start.
    sighting: proximity at which a robot's report counts as a sighting of the target,
        0..1; default 0.95.
    target_prior_weight: how many sightings the mission target is worth when the cloud
        centre is estimated, >= 0; default 10.
    step_s: the robots' motion step, modelled seconds per round, > 0; default 1.0 (as
        `AgentConfig.step_s`). Every round after round 0 lasts it on the modelled clock.
    paced: the robots take their steps in wall time (`AgentConfig.paced`): a round waits for
        the step and its wall time already covers it; False (default): the step takes no
        wall time and is added to the round's modelled duration.
    admission_rounds: rounds a member that has never reported is waited for, 1..1000;
        default 5. After that it is sent updates but not waited for (coordinator.admission).
    max_members: most robots the coordinator keeps a slot for, >= 1; default 65 535 (what
        per-robot updates address). Tokens of further new robots are counted
        `members_refused` and ignored, so a flood of tokens costs a bounded table.
    silent_rounds: rounds in a row without a single report after which the mission ends
        unconverged, 0..1000 (0: never); default 20. Robots that all stopped (a forged
        MissionComplete, a partition of the whole swarm) leave tokens but send nothing, and
        a mission that nobody takes part in should end, not run its remaining rounds empty.
    batched_intake: take the reports through the transport's batched intake (True,
        default: reports from other sessions, several times the callback's throughput), or
        through the callback intake (False: for robots on the coordinator's own session,
        whose puts would otherwise hand the GIL to the intake thread once per report).
    """

    strategy: str = "hybrid"
    params: StrategyParams | None = None
    iterations: int = 30
    tolerance: float = 1e-3
    stop_on: str = "state"
    encoding: str = "plane+s"
    target: tuple[float, float] = (8.0, 8.0)
    arena: tuple[float, float] = (10.0, 10.0)
    broadcast: bool = True
    expected_robots: int = 1
    join_timeout_s: float = 30.0
    deadline_s: float | None = None
    slack_s: float = 0.2
    slack_per_robot_s: float = 0.0005
    stall_s: float = 10.0
    complete_repeats: int = 0
    mission_id: int = 1
    tasks: tuple[tuple[float, float], ...] = ()
    leader: int | None = None
    roles: tuple[tuple[int, Role], ...] = ()
    sighting: float = 0.95
    target_prior_weight: float = 10.0
    step_s: float = 1.0
    paced: bool = False
    admission_rounds: int = DEFAULT_ADMISSION_ROUNDS
    max_members: int = 65_535
    silent_rounds: int = 20
    batched_intake: bool = True
    gateways: int = 0

    def __post_init__(self) -> None:
        check_one_of("strategy", self.strategy, STRATEGIES)
        defaults = strategy_params(self.strategy)
        if self.params is None:
            object.__setattr__(self, "params", defaults)
        elif not isinstance(self.params, (type(defaults), PositionParams)):  # a plug-in's
            raise ConfigError(
                "params",
                f"{type(self.params).__name__} are not the parameters of {self.strategy!r}",
            )
        check_whole("iterations", self.iterations, 0, U32_MAX)
        check_number("tolerance", self.tolerance, lo=0.0)
        check_one_of("stop_on", self.stop_on, STOP_ON)
        check_one_of("encoding", self.encoding, ENCODINGS)
        arena = check_pair("arena", self.arena)
        if not (arena[0] > 0 and arena[1] > 0):
            raise ConfigError("arena", f"{self.arena!r}: width and height must be > 0 m")
        target = check_pair("target", self.target)
        if not (0.0 <= target[0] <= arena[0] and 0.0 <= target[1] <= arena[1]):
            raise ConfigError(
                "target", f"{self.target!r} is outside the arena 0..{arena[0]} x 0..{arena[1]} m"
            )
        object.__setattr__(self, "arena", arena)
        object.__setattr__(self, "target", target)
        if not isinstance(self.broadcast, bool):
            raise ConfigError("broadcast", f"{self.broadcast!r} is not True or False")
        check_whole("expected_robots", self.expected_robots, 1, U32_MAX)
        check_number("join_timeout_s", self.join_timeout_s, lo=0.0, lo_open=True)
        if self.deadline_s is not None:
            check_number("deadline_s", self.deadline_s, lo=0.0, lo_open=True)
        check_number("slack_s", self.slack_s, lo=0.0)
        check_number("slack_per_robot_s", self.slack_per_robot_s, lo=0.0)
        check_number("stall_s", self.stall_s, lo=0.0)
        check_whole("mission_id", self.mission_id, 0, U32_MAX)
        check_whole("complete_repeats", self.complete_repeats, 0, 100)
        check_whole("silent_rounds", self.silent_rounds, 0, 1000)
        object.__setattr__(self, "tasks", tuple(check_pair("tasks", t) for t in self.tasks))
        if self.leader is not None:
            check_whole("leader", self.leader, 1, U32_MAX)
        roles = []
        for entry in self.roles:
            try:
                robot, role = entry
            except (TypeError, ValueError):
                raise ConfigError("roles", f"{entry!r} is not a (robot_id, role) pair") from None
            check_whole("roles", robot, 1, U32_MAX)
            roles.append((robot, _role(role)))
        object.__setattr__(self, "roles", tuple(roles))
        check_number("sighting", self.sighting, lo=0.0, hi=1.0)
        check_number("target_prior_weight", self.target_prior_weight, lo=0.0)
        check_number("step_s", self.step_s, lo=0.0, lo_open=True)
        if not isinstance(self.paced, bool):
            raise ConfigError("paced", f"{self.paced!r} is not True or False")
        check_whole("admission_rounds", self.admission_rounds, 1, 1000)
        check_whole("max_members", self.max_members, 1, U32_MAX)
        check_whole("gateways", self.gateways, 0, 4096)
        if self.gateways and gamma_rule(self.params) is None:
            raise ConfigError("gateways", "needs a strategy whose gamma is a function of "
                              f"(F_i, D_k): {', '.join(STRATEGIES)}; not {self.strategy!r} "
                              f"with {type(self.params).__name__}")
        if self.gateways and not self.broadcast:
            raise ConfigError("gateways", "needs broadcast updates (a RoundUpdate is one "
                              "frame for every robot)")

    @property
    def strategy_params(self) -> StrategyParams:
        """The strategy's parameters (never None after construction)."""
        assert self.params is not None
        return self.params

    def role_assignments(self) -> tuple[tuple[int, Role], ...]:
        """`roles`, with the leader (if any) first."""
        lead = () if self.leader is None else ((self.leader, Role.LEADER),)
        return lead + tuple(r for r in self.roles if r[0] != self.leader)


def _role(value: Any) -> Role:
    if isinstance(value, Role):
        return value
    if isinstance(value, str) and value.upper() in Role.__members__:
        return Role[value.upper()]
    allowed = ", ".join(r.name.lower() for r in Role)
    raise ConfigError("roles", f"{value!r} is not a role; allowed: {allowed}")
