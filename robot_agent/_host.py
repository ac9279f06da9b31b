"""The reference robots of one process stepped together: `RobotsHost`.

N `RobotAgent`s each subscribe to the broadcast, to mission control, tasks and roles, and
to their neighbours' positions and intents, and each runs its round's model in Python: a
round costs N deliveries of the one broadcast, N k of the neighbours' frames and N models.
The host holds the same robots in arrays (psi (N, d), positions, headings, batteries,
clocks, round windows), subscribes once to each of those keys, and on one delivery of an
update runs one vectorised mix, move and sense over the robots it applies to. It is the
batched form of `Robot`'s default hooks: the same formulas, in the same order, as
`RobotAgent` (`robot_agent._handlers`, `robot_agent._round`, `robot_agent.motion`);
tests/integration/test_robots_host.py checks the two against each other.

What stays per robot: its bus (node id, liveliness token, sequence numbers, frame tags,
link counters), so that the wire still carries one frame per robot on its own key; its six
seeded Generators (`RobotState.start`), whose conditional scalar draws (sensor noise, faults,
cloud samples, report spread) no vectorised draw reproduces, drawn in a loop over the robots
that draw; its task board (tasks are rare events, worked in a loop over the robots that
hold or heard of one); and its rare counters.

Hosted only on the `ideal` link (`hostable`): on a shaped link every subscription is a
receiver of its own, whose loss, latency and reassembly the link model decides for that
robot alone, and a robot's frames queue in its own radio; one subscription for the
process would be one receiver. Missions on other links run one `RobotAgent` per robot.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections import Counter
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from protocol import (
    U32_MAX,
    Encoding,
    Envelope,
    ErrorAlert,
    Family,
    LowBattery,
    MixingUpdate,
    MoveIntent,
    PositionReport,
    PositionUpdate,
    RobotMode,
    Role,
    RoleAssignment,
    RoundUpdate,
    StateReport,
    StatusUpdate,
    Strategy,
    TargetCloud,
    TaskComplete,
    keys,
)
from qswarm_net.errors import InvalidStateError, ProtocolError, TransportError
from qswarm_net.links import ON_TIME_S
from qswarm_net.quantum import fidelities, mix_states, state_from_position
from qswarm_net.strategies import local_gamma
from qswarm_net.transport import put_frames
from robot_agent._handlers import COORDINATOR
from robot_agent._host_clock import ModelledClocks
from robot_agent._host_control import ACTIVE, DONE, IDLE, PAUSED, RETURNING, HostControl
from robot_agent._host_view import HostedRobot
from robot_agent._state import GOLDEN_ANGLE as _GOLDEN_ANGLE
from robot_agent._state import RobotState
from robot_agent.config import AgentConfig
from robot_agent.motion import plan_rows
from robot_agent.sensors import MAX_TIME_LEFT_S, SENSOR_FAULT_CODE
from robot_agent.tasks import TaskBoard

if TYPE_CHECKING:
    from qswarm_net.transport import Bus, Subscription

__all__ = ["HostedRobot", "RobotsHost", "hostable"]

log = logging.getLogger("robot_agent")

_IDLE, _ACTIVE, _PAUSED, _RETURNING, _DONE = IDLE, ACTIVE, PAUSED, RETURNING, DONE
_SENSOR_FAULT_TEXT = "proximity sensor fault"
TIMER_SLACK = 1 / 16
"""The fraction of its period by which the host's one timer may send a robot's periodic
message early, so that the robots whose StatusUpdate or PositionUpdate falls due within
that span share one wake-up: their phases spread them over the period, and a wake-up per
robot would cost the O(N) look at every robot's clock N times a period. Each robot still
sends one message a period, on its own grid (`run_periodic`)."""
_PER_ROUND = (StateReport, MoveIntent)
"""What each hosted robot sends every round: their senders are made before the mission
(in a client session, Zenoh publishers, whose declarations would otherwise fall in the
first rounds)."""
_HOT = ("applied", "clocked", "reports", "moves")
"""The counters every robot counts every round: kept in arrays, not in N Counters."""


def hostable(config: AgentConfig, link: Any) -> bool:
    """Whether a reference robot of `config` on `link` can be hosted (the module docstring)."""
    return bool(link.is_ideal)


_OWN = frozenset({"robot_id", "neighbours", "initial_state"})
"""The settings that are each robot's own; the robots of one host share every other."""


def _common(config: AgentConfig) -> tuple:
    """What the robots of one host share: the config's values but for each robot's own."""
    import dataclasses

    return tuple(getattr(config, f.name) for f in dataclasses.fields(config)
                 if f.name not in _OWN)


class RobotsHost(HostControl):
    """The reference robots `configs` (one `AgentConfig` each, equal but for robot_id,
    neighbours and initial_state), each with its bus `buses[i]` (whose node id is its
    robot id), and `listen`, the bus the host subscribes on (one that is no robot's: a
    robot killed takes only its own bus). `robots` maps each id to its `HostedRobot`, the
    per-robot view (`psi`, `position`, `mode`, `counters`, ...) that a `RobotAgent` offers.

    `await host.run()` subscribes, announces every robot, takes part in the rounds until
    every robot is done (or `aclose()`), and returns.
    """

    def __init__(self, buses: Sequence[Bus], configs: Sequence[AgentConfig], *,
                 listen: Bus) -> None:
        if not configs or len(buses) != len(configs):
            raise ValueError("a host needs one bus per robot, and at least one robot")
        common = _common(configs[0])
        if any(_common(c) != common for c in configs):
            raise ValueError("the robots of one host share their settings")
        for bus, cfg in zip(buses, configs, strict=True):
            if bus.node_id != cfg.robot_id:
                raise ValueError(f"robot {cfg.robot_id} is not the node id of its bus")
        self.config = cfg = configs[0]
        self.buses = list(buses)
        self.configs = list(configs)
        self.listen = listen
        self.link = listen.link
        n = self.n = len(configs)
        self.ids = np.array([c.robot_id for c in configs], dtype=np.int64)
        self._row = {int(i): r for r, i in enumerate(self.ids)}
        seeded = [RobotState.seeded(c) for c in configs]  # each robot's own streams
        self.encoding = Encoding.from_label(cfg.encoding)
        self.arena = np.array(cfg.arena, dtype=np.float64)
        self.pos = np.array([s.start for s in seeded])
        self.home = self.pos.copy()
        self.initial_states = [c.initial_state for c in configs]
        self.psi = self._initial_psis(np.zeros(n))
        self.sensor_rngs = [s.sensor_rng for s in seeded] if cfg.sensor_sigma > 0 else []
        # the streams a setting never draws from are not kept (each is drawn by its one use)
        self.fault_rngs = [s.fault_rng for s in seeded] if cfg.fault_probability > 0 else []
        self.cloud_rngs = [s.cloud_rng for s in seeded] if cfg.sample_cloud else []
        self.spread_rngs = [s.spread_rng for s in seeded] if cfg.report_spread_s > 0 else []
        self.boards = [TaskBoard(c.robot_id, rate=c.task_rate) for c in configs]
        self.phase = np.array([s.timer_phase for s in seeded])
        self.tie = (self.ids * _GOLDEN_ANGLE) % (2.0 * math.pi)
        self.max_step = cfg.max_speed * cfg.step_s
        self.heading = np.zeros(n)
        self.mode = np.full(n, _IDLE, dtype=np.int8)
        self.resume_mode = np.full(n, _ACTIVE, dtype=np.int8)
        self.scout = np.zeros(n, dtype=bool)
        self.roles = [Role.WORKER] * n
        self.mission_id: list[int | None] = [None] * n
        self.started_ns = np.zeros(n, dtype=np.uint64)
        self.last_round = np.full(n, -1, dtype=np.int64)
        self.report_round = np.full(n, -1, dtype=np.int64)
        self.reported = np.zeros_like(self.psi)
        self.has_reported = np.zeros(n, dtype=bool)
        self.proximity = np.zeros(n)
        self.error_code = np.zeros(n, dtype=np.int64)
        self.target = np.zeros((n, 2))
        self.has_target = np.zeros(n, dtype=bool)
        self.cloud = np.zeros((n, 2))
        self.sigma = np.zeros(n)
        self.has_cloud = np.zeros(n, dtype=bool)
        self.cloud_round = np.full(n, -1, dtype=np.int64)
        # the battery (`Battery`), in arrays
        self.level = np.full(n, cfg.battery_initial)
        self.below_low = self.level < cfg.battery_low
        self.below_critical = self.level < cfg.battery_critical
        self.t_battery = np.zeros(n)
        self.clocks = ModelledClocks(self.link, n, step_s=cfg.step_s, paced=cfg.paced)
        # the round window (`RoundFollower`), in arrays
        self.latest = np.zeros(n, dtype=np.int64)
        self.following = np.zeros(n, dtype=bool)
        self.candidate = np.full(n, -1, dtype=np.int64)
        self.seen = np.zeros(n, dtype=np.int64)
        # the neighbours' last sightings: columns of the ids any hosted robot hears
        heard_ids = sorted({j for c in configs for j in c.neighbours})
        self._col = {j: c for c, j in enumerate(heard_ids)}
        k = max((len(c.neighbours) for c in configs), default=0)
        self.nbr = np.full((n, k), len(heard_ids), dtype=np.intp)  # the pad column
        for r, c in enumerate(configs):
            self.nbr[r, :len(c.neighbours)] = [self._col[j] for j in c.neighbours]
        m = len(heard_ids) + 1
        self.heard_xy = np.zeros((m, 2))
        self.heard_t = np.full(m, -np.inf)
        self.intent_xy = np.zeros((m, 2))
        self.intent_t = np.full(m, -np.inf)
        self.hot = {name: np.zeros(n, dtype=np.int64) for name in _HOT}
        self.rare: list[Counter[str]] = [Counter() for _ in range(n)]
        self.alive = np.ones(n, dtype=bool)
        self.robots = {int(i): HostedRobot(self, r) for r, i in enumerate(self.ids)}
        self._subs: list[Subscription] = []
        self._stop = asyncio.Event()
        self._timer: asyncio.TimerHandle | None = None
        self._due: list[tuple[float, NDArray[np.float64], Callable[[NDArray[np.intp], float],
                                                                   None]]] = []
        self._waiters: list[asyncio.Event] = []
        self.started = asyncio.Event()

    # -- counting ---------------------------------------------------------------------------

    def count(self, rows: Any, name: str, n: int = 1) -> None:
        """Count `name` for each robot of `rows` (indices or a mask)."""
        if name in self.hot:
            self.hot[name][rows] += n
            return
        idx = np.flatnonzero(rows) if getattr(rows, "dtype", None) is np.dtype(bool) else rows
        for r in np.atleast_1d(idx):
            self.rare[int(r)][name] += n

    def counters(self, r: int) -> Counter[str]:
        out = Counter(self.rare[r])
        for name, values in self.hot.items():
            if values[r]:
                out[name] = int(values[r])
        return out

    def clock_of(self, r: int, loop_time: float) -> float:
        return float(self.clocks.now(loop_time, np.array([r]))[0])

    # -- sending ----------------------------------------------------------------------------

    def send(self, r: int, message: Any) -> None:
        """Robot r's message, on its own bus: one frame on its own key, on Zenoh when this
        returns (the `ideal` link; an agent's outbox sends so there too).

        Not from a thread of the host's own: zenoh-python lets go of the GIL in each put,
        and a thread that puts while the loop computes waits for the GIL again at every
        put (measured: rounds 1.8x slower at 1 000 robots, docs/performance.md)."""
        self.send_batch([(r, message)])

    def send_all(self, r: int, messages: list[Any]) -> None:
        self.send_batch([(r, m) for m in messages])

    def send_batch(self, batch: list[tuple[int, Any]]) -> None:
        """(row, message) pairs, in order: encoded first, then put back to back
        (`put_frames`: Zenoh batches them)."""
        frames = []
        alive, buses = self.alive, self.buses
        for r, message in batch:
            if not alive[r]:
                continue
            try:
                frames.append(buses[r].outgoing(message))
            except TransportError:
                self.rare[r]["bus_closed"] += 1
                self._leave(r)
            except ProtocolError:
                self.rare[r]["unsendable"] += 1
                log.exception("node %d could not send a %s", self.ids[r],
                              type(message).__name__)
        put_frames(frames)

    def status(self, r: int) -> StatusUpdate:
        return StatusUpdate(float(self.level[r]), RobotMode(int(self.mode[r])),
                            int(self.error_code[r]))

    def _leave(self, r: int) -> None:
        """Robot r is gone (its bus closed): the host no longer steps it."""
        self.alive[r] = False
        if not self.alive.any():
            self._stop.set()

    # -- lifecycle --------------------------------------------------------------------------

    async def run(self) -> None:
        """Subscribe, announce every robot, take part until each is done or `aclose()`."""
        loop = asyncio.get_running_loop()
        now = loop.time()
        self.t_battery[:] = self.clocks.now(now)
        self._subscribe()
        for bus in self.buses:
            bus.prepare(*_PER_ROUND)
        for r, bus in enumerate(self.buses):
            bus.announce()
            if bus.authenticated:
                self.send(r, self.status(r))
        self._start_timers(now)
        self.started.set()
        self._notify()
        try:
            await self._stop.wait()
        finally:
            if self._timer is not None:
                self._timer.cancel()
            self._unsubscribe()
            self._notify()

    async def aclose(self) -> None:
        self._stop.set()
        self._unsubscribe()

    def kill(self, robot_id: int) -> None:
        """Robot `robot_id` stops at once (a crash): the host no longer steps it."""
        self._leave(self._row[robot_id])

    def _notify(self) -> None:
        if self._waiters:
            for event in self._waiters:
                event.set()
            self._waiters.clear()

    async def wait_until(self, predicate: Callable[[], bool], *, timeout: float) -> None:
        async with asyncio.timeout(timeout):
            while not predicate():
                event = asyncio.Event()
                self._waiters.append(event)
                await event.wait()

    def _subscribe(self) -> None:
        bus, swarm = self.listen, self.listen.swarm
        updates = (MixingUpdate, TargetCloud, RoundUpdate)
        subs = [
            bus.subscribe(keys.update_key(swarm, None),
                          self._guard(self.on_update, fan=Family.UPDATE), kinds=updates),
            bus.subscribe(keys.global_key(swarm), self._guard(self.on_global, fan=Family.GLOBAL)),
            bus.subscribe(keys.family_pattern(swarm, Family.TASK),
                          self._guard(self.on_task, fan=Family.TASK)),
            bus.subscribe(keys.family_pattern(swarm, Family.ROLES),
                          self._guard(self.on_role, fan=Family.ROLES), kinds=(RoleAssignment,)),
        ]
        # an update for one robot (per-robot updates) is on that robot's key
        row_of = {keys.update_key(swarm, i): r for r, i in enumerate(self.ids.tolist())}
        on_update = self.on_update

        def on_own_update(env: Envelope, key: str) -> None:
            on_update(env, only=row_of[key])

        subs.append(bus.subscribe_keys(list(row_of), self._guard(on_own_update, keyed=True),
                                       kinds=updates))
        # the neighbours' sightings, only where the model reads them: positions feed
        # hybrid's consensus, intents that too and the separation push (a reference robot
        # has no hook that would read them otherwise). On the neighbours' own keys, not on
        # the family's wildcard: a process hears its robots' neighbours, not the swarm.
        cfg = self.config
        hybrid = cfg.strategy == Strategy.HYBRID
        loop = asyncio.get_running_loop()
        heard = list(self._col)
        if heard and hybrid:
            subs.append(bus.subscribe_keys(
                [keys.robot_key(swarm, Family.LOCALIZATION, j) for j in heard],
                self._sighting(loop, intent=False), kinds=(PositionUpdate,), threadsafe=True))
        if heard and (hybrid or cfg.min_separation > 0.0):
            subs.append(bus.subscribe_keys(
                [keys.robot_key(swarm, Family.MOTION, j) for j in heard],
                self._sighting(loop, intent=True), kinds=(MoveIntent,), threadsafe=True))
        self._subs = subs

    def _unsubscribe(self) -> None:
        subs, self._subs = self._subs, []
        for sub in subs:
            sub.close()

    def _guard(self, handler: Callable[..., None], *, fan: Family | None = None,
               keyed: bool = False) -> Callable[[Envelope, str], None]:
        """`handler(envelope)` (`handler(envelope, key)` if `keyed`), its failures counted
        and logged; with `fan`, one delivery of that family is counted once per robot here
        that heard it, as N agents' subscriptions counted it (the delivery ratios of
        experiments read these counts)."""
        delivered = self.listen.stats.delivered

        def guarded(env: Envelope, key: str) -> None:
            if fan is not None:
                hearing = int(np.count_nonzero(self.alive & (self.mode != _DONE)))
                if hearing > 1:
                    delivered[fan.value] += hearing - 1
            try:
                if keyed:
                    handler(env, key)
                else:
                    handler(env)
            except Exception:
                self.rare[0]["internal_error"] += 1
                log.exception("the robots host failed on a %s", type(env.message).__name__)
            self._notify()

        return guarded

    def _sighting(self, loop: asyncio.AbstractEventLoop, *, intent: bool
                  ) -> Callable[[Envelope, str], None]:
        """A neighbour's PositionUpdate or MoveIntent, kept as its last sighting (thread
        safe: stores into arrays; `loop.time` is the monotonic clock). One delivery is
        counted once per hosted robot that has the sender for a neighbour, as their own
        subscriptions counted it."""
        col, clock = self._col, loop.time
        heard_xy, heard_t, intent_xy, intent_t = (self.heard_xy, self.heard_t,
                                                  self.intent_xy, self.intent_t)
        more = (np.bincount(self.nbr.ravel(), minlength=len(col) + 1) - 1).tolist()
        family = (Family.MOTION if intent else Family.LOCALIZATION).value
        count = self.listen.count_delivered

        def on_sighting(env: Envelope, key: str) -> None:
            c = col.get(env.sender)
            if c is None:
                return
            if more[c] > 0:
                count(family, more[c])
            m, t = env.message, clock()
            heard_xy[c, 0], heard_xy[c, 1] = m.x, m.y
            heard_t[c] = t
            if intent:
                intent_xy[c, 0], intent_xy[c, 1] = m.x, m.y
                intent_t[c] = t

        return on_sighting

    # -- timers -----------------------------------------------------------------------------

    def _start_timers(self, now: float) -> None:
        cfg = self.config
        start = self.clocks.now(now)
        for period, job in ((cfg.status_period_s, self._status_tick),
                            (cfg.position_period_s, self._position_tick)):
            if period > 0:
                self._due.append((period, start + self.phase * period, job))
        self._plan()

    def _plan(self) -> None:
        """Set the one loop timer of every robot's periodic messages for the next due one."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if not self._due or self._stop.is_set():
            return
        loop = asyncio.get_running_loop()
        now = loop.time()
        delay = min(float(self.clocks.wall_until(due, now)[self.alive].min(initial=np.inf))
                    for _, due, _ in self._due)
        if math.isfinite(delay):
            self._timer = loop.call_later(max(delay, 0.0), self._wake)

    def _wake(self) -> None:
        self._timer = None
        if self._stop.is_set():
            return
        for _ in range(1000):  # what is due, until the next call is ahead (`run_periodic`)
            wall_now = asyncio.get_running_loop().time()
            now = self.clocks.now(wall_now)
            for period, due, job in self._due:
                # what falls due within TIMER_SLACK of the period goes now, together
                rows = np.flatnonzero((due <= now + TIMER_SLACK * period + ON_TIME_S)
                                      & self.alive)
                if rows.size:
                    job(rows, wall_now)
                    due[rows] += period * (np.floor(np.maximum(now[rows] - due[rows], 0.0)
                                                    / period) + 1)
            delay = min(float(self.clocks.wall_until(due, wall_now)[self.alive]
                              .min(initial=np.inf)) for _, due, _ in self._due)
            if delay > 0:
                break
        self._plan()
        self._notify()

    def _status_tick(self, rows: NDArray[np.intp], now: float) -> None:
        self.drain_clock(rows, now, None)
        for r in rows.tolist():
            self.send(r, self.status(r))

    def _position_tick(self, rows: NDArray[np.intp], now: float) -> None:
        pos, heading = self.pos[rows].tolist(), self.heading[rows].tolist()
        for r, (x, y), h in zip(rows.tolist(), pos, heading, strict=True):
            self.send(r, PositionUpdate(x, y, h))

    # -- the battery ------------------------------------------------------------------------

    def drain(self, rows: NDArray[np.intp], used: NDArray[np.float64]
              ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """`Battery.drain` of `rows` by `used` (charge); the low and critical crossings."""
        cfg = self.config
        level = np.maximum(0.0, self.level[rows] - used)
        self.level[rows] = level
        low = ~self.below_low[rows] & (level < cfg.battery_low)
        critical = ~self.below_critical[rows] & (level < cfg.battery_critical)
        self.below_low[rows] |= low
        self.below_critical[rows] |= critical
        return low, critical

    def drain_clock(self, rows: NDArray[np.intp], now: float,
                    out: dict[int, list[Any]] | None) -> None:
        """`RoundStep.drain_clock` of `rows`: crossings said in `out` (or sent now)."""
        clock = self.clocks.now(now, rows)
        seconds = np.maximum(clock - self.t_battery[rows], 0.0)
        self.t_battery[rows] = clock
        low, critical = self.drain(rows, self.config.drain_per_s * seconds)
        self._crossings(rows, low, critical, out)

    def _crossings(self, rows: NDArray[np.intp], low: NDArray[np.bool_],
                   critical: NDArray[np.bool_], out: dict[int, list[Any]] | None) -> None:
        crossed = low | critical
        if not crossed.any():
            return
        cfg = self.config
        rate = cfg.drain_per_s + cfg.drain_per_m * max(cfg.max_speed, 0.0)
        for r, lo, cr in zip(rows[crossed].tolist(), low[crossed].tolist(),
                             critical[crossed].tolist(), strict=True):
            said: list[Any] = out.setdefault(r, []) if out is not None else []
            if lo:
                self.rare[r]["low_battery"] += 1
                left = MAX_TIME_LEFT_S if rate <= 0.0 else min(float(self.level[r]) / rate,
                                                               MAX_TIME_LEFT_S)
                said.append(LowBattery(float(self.level[r]), left))
            if cr:
                self.rare[r]["critical_battery"] += 1
                self.go_home(r, "battery_return")
            if out is None:
                self.send_all(r, said)

    def go_home(self, r: int, reason: str) -> None:
        if self.mode[r] == _ACTIVE:
            self.mode[r] = _RETURNING
        elif self.mode[r] == _PAUSED and self.resume_mode[r] == _ACTIVE:
            self.resume_mode[r] = _RETURNING
        else:
            return
        self.rare[r][reason] += 1
        self.send(r, self.status(r))

    # -- updates ----------------------------------------------------------------------------

    def _follow(self, rows: NDArray[np.intp], round_k: int) -> tuple[NDArray[np.intp],
                                                                      NDArray[np.intp]]:
        """`RoundFollower.judge` of `rows` for round k: (accepted rows, of them the jumps)."""
        window = self.config.round_window
        latest = self.latest[rows]
        inside = ~self.following[rows] | (np.abs(round_k - latest) <= window)
        ok = rows[inside]
        self.latest[ok] = np.where(self.following[ok], np.maximum(self.latest[ok], round_k),
                                   round_k)
        self.following[ok] = True
        self.candidate[ok] = -1
        self.seen[ok] = 0
        jumps = []
        for r in rows[~inside].tolist():  # outside the window: rare, one by one
            cand = int(self.candidate[r])
            if cand >= 0 and round_k == cand:
                continue
            if cand >= 0 and cand < round_k <= cand + window:
                self.seen[r] += 1
            else:
                self.seen[r] = 1
            self.candidate[r] = round_k
            if self.seen[r] < self.config.round_confirmations:
                continue
            self.latest[r], self.candidate[r], self.seen[r] = round_k, -1, 0
            jumps.append(r)
        self.count(rows[~inside][~np.isin(rows[~inside], jumps)], "round_out_of_window")
        jumps_a = np.array(jumps, dtype=np.intp)
        return np.sort(np.concatenate([ok, jumps_a])), jumps_a

    def on_update(self, env: Envelope, *, only: int | None = None) -> None:
        """An update on the broadcast key (every robot here hears it), or on robot `only`'s
        own key."""
        m = env.message
        rows = np.flatnonzero(self.alive & (self.mode != _DONE))
        if only is not None:
            rows = rows[rows == only]
        paused = rows[self.mode[rows] == _PAUSED]
        self.count(paused, "paused_update")
        rows = rows[self.mode[rows] != _PAUSED]
        if env.sender != COORDINATOR:
            self.count(rows, "not_coordinator")
            return
        rows, jumps = self._follow(rows, m.round)
        if jumps.size:
            self.last_round[jumps], self.cloud_round[jumps] = -1, -1
            self.count(jumps, "round_jump")
        if not rows.size:
            return
        if type(m) is TargetCloud:
            self._apply_cloud(rows, m.round, m.x, m.y, m.sigma)
        elif type(m) is RoundUpdate:
            self._apply_round_update(rows, m)
        else:
            self._apply_mixing(rows, m)

    def _apply_cloud(self, rows: NDArray[np.intp], round_k: int, x: float, y: float,
                     sigma: float) -> None:
        stale = round_k < self.cloud_round[rows]
        self.count(rows[stale], "stale_cloud")
        rows = rows[~stale]
        self.cloud[rows] = (x, y)
        self.sigma[rows] = sigma
        self.has_cloud[rows] = True
        self.cloud_round[rows] = round_k
        self.count(rows, "cloud")

    def _addressed(self, rows: NDArray[np.intp], ids: NDArray[Any]
                   ) -> tuple[NDArray[np.bool_], NDArray[np.intp]]:
        """Which of `rows` the ascending (or not) `ids` list, and where (first entry)."""
        if ids.shape[0] > 1 and not bool(np.all(ids[1:] > ids[:-1])):
            unique, first = np.unique(ids, return_index=True)
            i = np.minimum(unique.searchsorted(self.ids[rows]), max(unique.shape[0] - 1, 0))
            found = unique[i] == self.ids[rows] if unique.shape[0] else np.zeros(rows.shape, bool)
            return found, first[i]
        i = np.minimum(ids.searchsorted(self.ids[rows]), max(ids.shape[0] - 1, 0))
        found = ids[i] == self.ids[rows] if ids.shape[0] else np.zeros(rows.shape, bool)
        return found, i

    def _apply_mixing(self, rows: NDArray[np.intp], m: MixingUpdate) -> None:
        if m.target.shape[0] != self.encoding.dim:
            self.count(rows, "wrong_dimension")
            return
        if m.robot_ids.shape[0] == 0:  # no gains: the round's clock for every robot
            self._mix_and_step(rows, m.round, None, m.target)
            return
        found, at = self._addressed(rows, m.robot_ids)
        self.count(rows[~found], "not_addressed")
        self._mix_and_step(rows[found], m.round, m.gammas[at[found]].astype(np.float64),
                           m.target)

    def _apply_round_update(self, rows: NDArray[np.intp], m: RoundUpdate) -> None:
        """Gateway mode (`own_gamma`, vectorised), then the cloud as the round's TargetCloud."""
        if m.target_psi.shape[0] != self.encoding.dim:
            self.count(rows, "wrong_dimension")
            return
        if m.excluded.shape[0]:
            excluded = np.isin(self.ids[rows], m.excluded)
            self.count(rows[excluded], "not_addressed")
            rows = rows[~excluded]
        unheard = ~self.has_reported[rows]
        if m.unheard.shape[0]:
            unheard |= np.isin(self.ids[rows], m.unheard)
        fidelity = np.full(rows.shape[0], m.fidelity)
        if (~unheard).any():
            fidelity[~unheard] = fidelities(self.reported[rows[~unheard]], m.target_psi)
        gamma = np.clip(local_gamma(fidelity, m.distance, m.gamma_min, m.kappa, m.gamma_max),
                        0.0, 1.0).astype(np.float32).astype(np.float64)
        stepped = self._mix_and_step(rows, m.round, gamma, m.target_received())
        if stepped.size:
            self._apply_cloud(stepped, m.round, m.x, m.y, m.sigma)

    def _mix(self, rows: NDArray[np.intp], gammas: NDArray[np.float64],
             target: NDArray[np.complex128]) -> NDArray[np.bool_]:
        """Robot.mix of `rows` (one product); the rows whose update was not a valid mix are
        counted `bad_update` and left as they were. Returns the rows mixed."""
        try:
            self.psi[rows] = mix_states(self.psi[rows], gammas, target)
            return np.ones(rows.shape[0], dtype=bool)
        except InvalidStateError:
            ok = np.zeros(rows.shape[0], dtype=bool)
            for i, (r, g) in enumerate(zip(rows.tolist(), gammas.tolist(), strict=True)):
                try:
                    self.psi[r] = mix_states(self.psi[r], g, target)
                    ok[i] = True
                except InvalidStateError:
                    self.rare[r]["bad_update"] += 1
            return ok

    def _mix_and_step(self, rows: NDArray[np.intp], round_k: int,
                      gammas: NDArray[np.float64] | None, target: NDArray[np.complex128]
                      ) -> NDArray[np.intp]:
        """Update `round_k` of `rows` and their round step; returns the rows stepped."""
        last = self.last_round[rows]
        self.count(rows[round_k < last], "stale_update")
        self.count(rows[round_k == last], "duplicate_update")
        keep = round_k > last
        if round_k >= U32_MAX:
            self.count(rows[keep], "round_overflow")
            return rows[:0]
        rows = rows[keep]
        if gammas is not None:
            gammas = gammas[keep]
        idle = rows[self.mode[rows] == _IDLE]
        for r in idle.tolist():
            self._join_late(r)
        if gammas is not None:
            ok = self._mix(rows, gammas, target)
            rows = rows[ok]
        self.last_round[rows] = round_k
        self.count(rows, "applied" if gammas is not None else "clocked")
        self.step(rows, round_k + 1)
        return rows

    # -- the round step ---------------------------------------------------------------------

    def step(self, rows: NDArray[np.intp], report_round: int) -> None:
        """`RoundStep.step` of `rows` at once: move, sense, work, report round k + 1."""
        if not rows.size:
            return
        loop = asyncio.get_running_loop()
        now = loop.time()
        cfg = self.config
        out: dict[int, list[Any]] = {}
        self.clocks.step(now, rows)
        self.drain_clock(rows, now, out)
        moving = rows[((self.mode[rows] == _ACTIVE) | (self.mode[rows] == _RETURNING))
                      & (self.level[rows] > 0.0)]
        intents = self._move(moving, now, out) if moving.size else {}
        self.sense(rows, out)
        active = rows[self.mode[rows] == _ACTIVE]
        working = [r for r in active.tolist() if self.boards[r].current is not None]
        if working:
            clock = self.clocks.now(now, np.array(working))
            for r, t in zip(working, clock.tolist(), strict=True):
                work = self.boards[r].step(now=t)
                if work and type(work[-1]) is TaskComplete:
                    self.rare[r]["task_done" if work[-1].success else "task_failed"] += 1
                out.setdefault(r, []).extend(work)
        reports = self.reports(rows, report_round)
        after = cfg.step_s if cfg.paced else 0.0
        spread = cfg.report_spread_s
        batch: list[tuple[int, Any]] = []
        for i, r in enumerate(rows.tolist()):
            intent = intents.get(r)  # only when nothing was said before the move
            said = out.get(r)
            if said is None and not (spread > 0.0 or after > 0.0):
                batch.append((r, reports[i]))  # the common case: report and intent
                if intent is not None:
                    batch.append((r, intent))
                continue
            messages = [reports[i]]
            if intent is not None:
                messages.append(intent)
            if said is not None:
                messages += said
            if spread > 0.0 or after > 0.0:
                self._answer(r, messages, after, spread)
            else:
                batch.extend((r, m) for m in messages)
        self.send_batch(batch)
        for r in rows.tolist():
            if self.boards[r].current is None:
                self.claim(r)
        self._plan()  # the clocks changed pace: the timers look again

    def _answer(self, r: int, messages: list[Any], after_s: float, spread: float) -> None:
        if spread > 0.0 or after_s > 0.0:
            extra = float(self.spread_rngs[r].uniform(0.0, spread)) if spread > 0.0 else 0.0
            asyncio.get_running_loop().call_later(self.link.modelled_to_real(after_s + extra),
                                                  self.send_all, r, messages)
        else:
            self.send_all(r, messages)

    def reports(self, rows: NDArray[np.intp], round_k: int) -> list[Any]:
        """The reports of round `round_k` of `rows`, built from the arrays in one pass."""
        xs, ys = self.pos[rows, 0].tolist(), self.pos[rows, 1].tolist()
        prox = self.proximity[rows].tolist()
        if self.config.report == "position":
            out: list[Any] = [PositionReport(round_k, x, y, s)
                              for x, y, s in zip(xs, ys, prox, strict=True)]
        else:
            psi = self.psi[rows]
            enc = self.encoding
            out = [StateReport(round_k, enc, psi[i], x, y, s)
                   for i, (x, y, s) in enumerate(zip(xs, ys, prox, strict=True))]
            self.reported[rows] = _as_received(psi)
            self.has_reported[rows] = True
        self.report_round[rows] = round_k
        self.count(rows, "reports")
        return out

    def _move(self, rows: NDArray[np.intp], now: float, out: dict[int, list[Any]]
              ) -> dict[int, MoveIntent]:
        """`RoundStep._move` of `rows` (plan_xy, vectorised); the MoveIntents said."""
        cfg = self.config
        since = now - self.link.modelled_to_real(cfg.heard_within_s)
        x, y = self.pos[rows, 0], self.pos[rows, 1]
        returning = self.mode[rows] == _RETURNING
        max_step = self.max_step * np.where(self.scout[rows], cfg.scout_speed_factor, 1.0)
        ax, ay = self._attractor(rows)
        ax = np.where(returning, self.home[rows, 0], ax)
        ay = np.where(returning, self.home[rows, 1], ay)
        nbr = self.nbr[rows]
        hybrid = np.full(rows.shape[0], cfg.strategy == Strategy.HYBRID) & ~returning
        neighbours = intents = None
        if hybrid.any():
            neighbours = (self.heard_xy[nbr, 0], self.heard_xy[nbr, 1],
                          self.heard_t[nbr] >= since)
        if cfg.min_separation > 0.0:
            intents = (self.intent_xy[nbr, 0], self.intent_xy[nbr, 1],
                       self.intent_t[nbr] >= since)
        # RETURNING: pure-cptp toward home, beta 1, no neighbours (`RoundStep._move`)
        nx, ny = plan_rows(x, y, attractor=(ax, ay), hybrid=hybrid,
                           beta=np.where(returning, 1.0, cfg.beta), attraction=cfg.attraction,
                           neighbours=neighbours, intents=intents,
                           min_separation=cfg.min_separation, max_step=max_step,
                           arena=(float(self.arena[0]), float(self.arena[1])),
                           tie_angle=self.tie[rows])
        mx, my = nx - x, ny - y
        metres = np.hypot(mx, my)
        moved = metres != 0.0
        rows, nx, ny, mx, my, metres = (rows[moved], nx[moved], ny[moved], mx[moved],
                                        my[moved], metres[moved])
        if not rows.size:
            return {}
        self.pos[rows, 0], self.pos[rows, 1] = nx, ny
        self.heading[rows] = np.arctan2(my, mx)
        low, critical = self.drain(rows, cfg.drain_per_m * metres)
        self._crossings(rows, low, critical, out)
        self.count(rows, "moves")
        step_s = cfg.step_s
        intents = {}
        for r, px, py, vx, vy in zip(rows.tolist(), nx.tolist(), ny.tolist(),
                                     (mx / step_s).tolist(), (my / step_s).tolist(),
                                     strict=True):
            intent = MoveIntent(px, py, vx, vy, step_s)
            said = out.get(r)
            if said is not None:
                said.append(intent)
            else:
                intents[r] = intent
        return intents

    def _attractor(self, rows: NDArray[np.intp]) -> tuple[NDArray[np.float64],
                                                           NDArray[np.float64]]:
        """`RoundStep._attractor` of `rows`: cloud (or a sample of it), target, or self."""
        point = self.pos[rows].copy()
        has_target = self.has_target[rows]
        point[has_target] = self.target[rows[has_target]]
        cloud = self.has_cloud[rows]
        point[cloud] = self.cloud[rows[cloud]]
        if self.config.sample_cloud and cloud.any():
            for i in np.flatnonzero(cloud).tolist():
                r = int(rows[i])
                point[i] = self.cloud[r] + self.cloud_rngs[r].normal(0.0, self.sigma[r], 2)
        return point[:, 0], point[:, 1]

    def sense(self, rows: NDArray[np.intp], out: dict[int, list[Any]]) -> None:
        """`RoundStep.sense` of `rows`: faults (seeded, per robot), then the reading."""
        cfg = self.config
        if cfg.fault_probability > 0.0:
            p = cfg.fault_probability
            fault = np.array([bool(self.fault_rngs[r].random() < p) for r in rows.tolist()],
                             dtype=bool)
            for r in rows[fault].tolist():
                self.rare[r]["sensor_fault"] += 1
                if self.error_code[r] != SENSOR_FAULT_CODE:
                    self.error_code[r] = SENSOR_FAULT_CODE
                    out.setdefault(r, []).append(ErrorAlert(SENSOR_FAULT_CODE, 1,
                                                            _SENSOR_FAULT_TEXT))
            rows = rows[~fault]
        self.error_code[rows] = 0
        known = self.has_target[rows] | self.has_cloud[rows]
        rows = rows[known]
        if not rows.size:
            return
        target = np.where(self.has_target[rows, None], self.target[rows], self.cloud[rows])
        distance = np.hypot(self.pos[rows, 0] - target[:, 0], self.pos[rows, 1] - target[:, 1])
        r2 = cfg.sensing_range * cfg.sensing_range
        clean = np.exp(-(distance * distance) / (2.0 * r2))
        sigma = cfg.sensor_sigma
        if sigma > 0.0:
            rngs = self.sensor_rngs
            noise = np.array([rngs[r].normal(0.0, sigma) for r in rows.tolist()])
        else:
            noise = 0.0
        self.proximity[rows] = np.minimum(1.0, np.maximum(0.0, clean + noise))

    def claim(self, r: int) -> None:
        board = self.boards[r]
        if self.mode[r] != _ACTIVE or not board.heard_of_any:
            return
        now = self.clock_of(r, asyncio.get_running_loop().time())
        claim = board.choose(float(self.pos[r, 0]), float(self.pos[r, 1]), now=now)
        if claim is not None:
            self.rare[r]["task_claimed"] += 1
            self.send(r, claim)

    def _initial_psis(self, s: NDArray[np.float64]) -> NDArray[np.complex128]:
        """`initial_psi` of every robot at once (proximities `s`)."""
        u = np.clip(self.pos / self.arena, 0.0, 1.0)
        if self.encoding is Encoding.LINE:
            psi = state_from_position(u[:, 0], s=s)
        elif self.encoding is Encoding.PLANE:
            psi = state_from_position(u[:, 0], u[:, 1])
        else:
            psi = state_from_position(u[:, 0], u[:, 1], s)
        for r, given in enumerate(self.initial_states):
            if given is not None:
                psi[r] = np.array(given, dtype=np.complex128)
        return psi

    def initial_psi(self, r: int, s: float) -> NDArray[np.complex128]:
        given = self.initial_states[r]
        if given is not None:
            return np.array(given, dtype=np.complex128)
        u = np.clip(self.pos[r] / self.arena, 0.0, 1.0)
        if self.encoding is Encoding.LINE:
            return state_from_position(u[0], s=s)
        if self.encoding is Encoding.PLANE:
            return state_from_position(u[0], u[1])
        return state_from_position(u[0], u[1], s)

    def _sense_one(self, r: int) -> list[Any]:
        out: dict[int, list[Any]] = {}
        self.sense(np.array([r], dtype=np.intp), out)
        return out.get(r, [])

    def _join_late(self, r: int) -> None:
        self.mode[r] = _ACTIVE
        self.rare[r]["late_join"] += 1
        said = self._sense_one(r)
        self.psi[r] = self.initial_psi(r, float(self.proximity[r]))
        self.send_all(r, said)
        self.send(r, self.status(r))


def _as_received(psi: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """`as_received` of each row, in one cast: a row whose imaginary parts are all 0 in
    float32 goes on the wire as float32 reals, which is what complex64 makes of it too
    (up to the sign of a zero imaginary part, which no fidelity sees)."""
    return psi.astype(np.complex64).astype(np.complex128)
