"""What a swarm run is made of: the one settings object behind `qswarm run`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from protocol import MAX_MIXING_ROBOTS, Encoding, Strategy
from qswarm_net.checks import check_number, check_one_of, check_pair, check_whole
from qswarm_net.errors import ConfigError
from qswarm_net.links import TIME_SCALE_RANGE
from qswarm_net.transport import SessionConfig

TOPOLOGIES = ("shared", "clients")

MAX_PER_ROBOT_ROBOTS = 65_535
"""Most robots of a swarm with per-robot updates (ids fit the 16-bit form of the wire);
with broadcast updates the limit is what one MixingUpdate carries, `MAX_MIXING_ROBOTS`."""


CHANNELS = ("local", "shared")
"""How a swarm's radio channel is modelled: in each process, or by one channel service."""


@dataclass(frozen=True, slots=True)
class SwarmConfig:
    """A coordinator and `robots` agents in one process.

    `link` is a profile name or a TOML file (see `qswarm links`). `topology` "shared" puts
    every node on one Zenoh session (the default: cheapest, see docs/performance.md);
    "clients" gives each node its own client session of one router session, as separate
    hosts would have. `session` is the Zenoh configuration of the session that listens
    (None: the embedded default, tcp/127.0.0.1:7447 or the next free port).
    `target` is in metres inside `arena` (None: 80 % of the way to the top right corner).
    `initial_states` (N, d) overrides the robots' initial psi (e.g. the paper's examples).
    `join_timeout_s`: wall seconds, from the coordinator's start (after the agents'), for
    all `robots` to become members; the mission fails (JoinTimeoutError) rather than start
    with part of the swarm.
    `step_s` is the robots' motion step, modelled seconds per round; with `pace` the run
    takes it in wall time (`step_s / time_scale` a round), so that it can be watched at the
    mission's modelled pace (docs/agents.md, "The modelled clock").
    `channel` "shared" (a coordinator process only) sends every frame of the swarm through
    its channel service (`qswarm channel`), "local" models the channel in each process.
    """

    robots: int = 10
    link: str = "ideal"
    strategy: str = "hybrid"
    iterations: int = 200
    tolerance: float = 1e-3
    seed: int = 0
    encoding: str = "plane+s"
    target: tuple[float, float] | None = None
    arena: tuple[float, float] = (10.0, 10.0)
    broadcast: bool = True
    time_scale: float | None = None
    swarm: str = "default"
    session: SessionConfig | None = None
    topology: str = "shared"
    neighbours: int = 6
    initial_states: np.ndarray | None = field(default=None, compare=False)
    strategy_params: tuple[tuple[str, Any], ...] = ()
    join_timeout_s: float = 30.0
    status_period_s: float = 1.0
    position_period_s: float = 1.0
    step_s: float = 1.0
    pace: bool = False
    channel: str = "local"

    def __post_init__(self) -> None:
        if self.broadcast:
            check_whole("robots", self.robots, 1, MAX_MIXING_ROBOTS,
                        alternative=f"up to {MAX_PER_ROBOT_ROBOTS} with per-robot updates "
                                    f"(one broadcast MixingUpdate carries {MAX_MIXING_ROBOTS})")
        else:
            check_whole("robots", self.robots, 1, MAX_PER_ROBOT_ROBOTS)
        check_one_of("strategy", self.strategy, Strategy.names())
        check_one_of("encoding", self.encoding, Encoding.labels())
        check_one_of("topology", self.topology, TOPOLOGIES)
        check_one_of("channel", self.channel, CHANNELS)
        check_whole("iterations", self.iterations, 1)
        check_number("tolerance", self.tolerance, lo=0.0)
        if self.time_scale is not None:
            check_number("time_scale", self.time_scale, lo=TIME_SCALE_RANGE[0],
                         hi=TIME_SCALE_RANGE[1])
        w, h = check_pair("arena", self.arena)
        if not (w > 0 and h > 0):
            raise ConfigError("arena", f"{self.arena!r}: width and height must be > 0 m")
        if self.target is not None:
            x, y = self.target
            if not (0.0 <= x <= w and 0.0 <= y <= h):
                raise ConfigError(
                    "target", f"{self.target!r} is outside the arena 0..{w} x 0..{h} m"
                )
        check_whole("neighbours", self.neighbours, 1)
        check_number("join_timeout_s", self.join_timeout_s, lo=0.0, lo_open=True)
        check_number("step_s", self.step_s, lo=0.0, lo_open=True)
        if not isinstance(self.pace, bool):
            raise ConfigError("pace", f"{self.pace!r} is not True or False")
        if self.initial_states is not None:
            states = np.asarray(self.initial_states)
            if states.ndim != 2 or states.shape[0] != self.robots:
                raise ConfigError(
                    "initial_states", f"shape {states.shape} is not ({self.robots}, d)"
                )

    @property
    def target_xy(self) -> tuple[float, float]:
        """The target in metres (the default one when none was given)."""
        if self.target is not None:
            return self.target
        return (0.8 * self.arena[0], 0.8 * self.arena[1])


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
