"""Everything one robot knows and is, in one dataclass that each part of the agent shares.

`RobotAgent` makes one `RobotState` and hands it to its parts (the message handlers, the
round step); none of them keeps state of its own about the robot. docs/architecture.md lists
which part reads and writes which field.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from protocol import Encoding, RobotMode, Role
from qswarm_net.quantum import state_from_position
from robot_agent._clock import ModelledClock
from robot_agent._follow import RoundFollower
from robot_agent.config import AgentConfig
from robot_agent.sensors import Battery, ProximitySensor, SensorFaults
from robot_agent.tasks import TaskBoard

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile

__all__ = ["GOLDEN_ANGLE", "RobotState", "Seeded", "Sighting"]

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
"""The step between robots' tie angles, rad: robot i sidesteps along i x this."""

class Seeded(NamedTuple):
    """A robot's seeded draws at switch-on (`RobotState.seeded`)."""

    start: NDArray[np.float64]
    """(x, y), m: its start (drawn in the arena, or the configured one)."""
    timer_phase: float
    sensor_rng: np.random.Generator
    fault_rng: np.random.Generator
    cloud_rng: np.random.Generator
    spread_rng: np.random.Generator


Sighting = tuple[float, float, float]
"""A neighbour's last position or intent: x, y in m, and the loop time it was heard, s."""


@dataclass(slots=True, eq=False)
class RobotState:
    """One robot's state. Positions in m (arena frame), times in loop (wall) seconds unless
    a name says modelled. Build it with `RobotState.start(config, time_scale=...)`."""

    config: AgentConfig
    encoding: Encoding
    link: LinkProfile
    """The link the robot talks on: its time scale turns modelled seconds into loop ones."""
    arena: NDArray[np.float64]
    """(width, height), m."""
    pos: NDArray[np.float64]
    """(x, y), m: where the robot is now."""
    home: NDArray[np.float64]
    """(x, y), m: where it started, where RETURNING leads."""
    psi: NDArray[np.complex128]
    """(d,) unit-norm amplitudes: the robot's quantum state."""
    sensor: ProximitySensor
    battery: Battery
    faults: SensorFaults
    tasks: TaskBoard
    cloud_rng: np.random.Generator
    """Samples of the target cloud (with `sample_cloud`)."""
    spread_rng: np.random.Generator
    """The moments of answers spread over `report_spread_s`."""
    timer_phase: float
    """Where in their periods this robot's timers fire, in [0, 1) (seeded)."""
    tie_angle: float
    """Direction of the sidestep when two robots would meet head on, rad (per robot)."""
    max_step: float
    """Longest move of one round at full speed, m."""
    heading: float = 0.0
    """Direction of the last move, rad."""
    mode: RobotMode = RobotMode.IDLE
    resume_mode: RobotMode = RobotMode.ACTIVE
    """The mode a MissionResume returns to."""
    role: Role = Role.WORKER
    mission_id: int | None = None
    started_ns: int = 0
    """The stamp of the MissionStart the robot follows: older mission control is a replay."""
    last_round: int = -1
    """The round of the last MixingUpdate applied (-1 before any)."""
    report_round: int = -1
    """The round of the last StateReport sent (-1 before any)."""
    reported: NDArray[np.complex128] | None = None
    """The psi of the last StateReport sent, as its receiver decodes it (float32 on the
    wire, `protocol.as_received`): a RoundUpdate's F_i is taken from it."""
    proximity: float = 0.0
    """The last proximity reading, in [0, 1]."""
    error_code: int = 0
    target: NDArray[np.float64] | None = None
    """The mission's target (x, y), m, once MissionStart came."""
    cloud: tuple[NDArray[np.float64], float] | None = None
    """The last TargetCloud applied: centre (x, y) and sigma, m."""
    cloud_round: int = -1
    rounds: RoundFollower = field(default_factory=RoundFollower)
    """The window of round numbers the robot believes (`robot_agent._follow`)."""
    heard: dict[int, Sighting] = field(default_factory=dict)
    """Neighbour id -> its last PositionUpdate or MoveIntent."""
    intents: dict[int, Sighting] = field(default_factory=dict)
    """Neighbour id -> its last MoveIntent."""
    t_battery: float = 0.0
    """Modelled clock time (`clock`) up to which the battery has been drained for time."""
    steps: ModelledClock | None = None
    """The robot's modelled clock (`clock`): the link's time plus the motion steps."""
    counters: Counter[str] = field(default_factory=Counter)
    """What the robot did and the input it ignored, by cause (docs/agents.md)."""

    @staticmethod
    def seeded(config: AgentConfig) -> Seeded:
        """What a robot draws from its seed when it is switched on (`Seeded`): the six
        streams of `SeedSequence([seed, robot_id]).spawn(6)`, two of them drawn at once."""
        seeds = np.random.SeedSequence([config.seed, config.robot_id]).spawn(6)
        start_rng, sensor_rng, fault_rng, cloud_rng, phase_rng, spread_rng = (
            np.random.default_rng(s) for s in seeds
        )
        arena = np.array(config.arena, dtype=np.float64)
        if config.start is None:
            start = start_rng.uniform(0.0, 1.0, 2) * arena
        else:
            start = np.array(config.start, dtype=np.float64)
        return Seeded(start, float(phase_rng.random()), sensor_rng, fault_rng, cloud_rng,
                      spread_rng)

    @classmethod
    def start(cls, config: AgentConfig, *, link: LinkProfile) -> RobotState:
        """The state of a robot that has just been switched on: idle, at its (seeded or
        configured) start, in its initial state."""
        start, timer_phase, sensor_rng, fault_rng, cloud_rng, spread_rng = cls.seeded(config)
        arena = np.array(config.arena, dtype=np.float64)
        state = cls(
            config=config,
            encoding=Encoding.from_label(config.encoding),
            link=link,
            arena=arena,
            pos=start,
            home=start.copy(),
            psi=np.zeros(0, dtype=np.complex128),
            sensor=ProximitySensor(
                sensing_range=config.sensing_range, sigma=config.sensor_sigma, rng=sensor_rng
            ),
            battery=Battery(
                initial=config.battery_initial,
                drain_per_m=config.drain_per_m,
                drain_per_s=config.drain_per_s,
                low=config.battery_low,
                critical=config.battery_critical,
            ),
            faults=SensorFaults(config.fault_probability, fault_rng),
            tasks=TaskBoard(config.robot_id, rate=config.task_rate),
            cloud_rng=cloud_rng,
            spread_rng=spread_rng,
            timer_phase=timer_phase,
            tie_angle=(config.robot_id * GOLDEN_ANGLE) % (2.0 * math.pi),
            max_step=config.max_speed * config.step_s,
            steps=ModelledClock(link, step_s=config.step_s, paced=config.paced),
            rounds=RoundFollower(window=config.round_window,
                                 confirmations=config.round_confirmations),
        )
        state.psi = state.initial_psi(0.0)
        return state

    @property
    def robot_id(self) -> int:
        return self.config.robot_id

    def initial_psi(self, s: float) -> NDArray[np.complex128]:
        """The configured initial state, or the product state of the position and s."""
        if self.config.initial_state is not None:
            return np.array(self.config.initial_state, dtype=np.complex128)
        u = np.clip(self.pos / self.arena, 0.0, 1.0)
        if self.encoding is Encoding.LINE:
            return state_from_position(u[0], s=s)
        if self.encoding is Encoding.PLANE:
            return state_from_position(u[0], u[1])
        return state_from_position(u[0], u[1], s)

    def modelled(self, loop_time: float) -> float:
        """A loop time in modelled seconds."""
        return self.link.real_to_modelled(loop_time)

    def clock(self, loop_time: float) -> float:
        """The robot's modelled clock at a loop time, s: the link's time (loop time x time
        scale) plus the motion steps that took no wall time (`ModelledClock`). Periodic
        messages, the battery and tasks follow it."""
        return self.steps.now(loop_time)

    def wall(self, modelled_s: float) -> float:
        """A span of modelled seconds in wall (loop) seconds."""
        return self.link.modelled_to_real(modelled_s)
