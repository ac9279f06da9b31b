"""The global node: membership, rounds, rho_swarm, gamma_i, the updates (docs/architecture.md)."""

from __future__ import annotations

import asyncio
import logging
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coordinator.admission import Admission
from coordinator.config import CoordinatorConfig
from coordinator.frames import GatewayTiming, gateway_timing, report_bytes
from coordinator.history import RoundHistory
from coordinator.partials import PARTIAL_REFUSED, PartialSum
from coordinator.planning import plan_positions, plan_round
from coordinator.rounds import ReportTable, RoundRecord, round_deadline
from coordinator.scoring import PositionScore, position_score
from coordinator.state import StateSnapshot
from coordinator.target import estimate_target, target_state
from coordinator.tasks import TaskBook, TaskTally
from coordinator.trust import QUARANTINE_ALERT_CODE, TrustGate
from protocol import (
    MAX_MIXING_ROBOTS,
    Encoding,
    GlobalAlert,
    MissionComplete,
    MissionStart,
    MixingUpdate,
    PartialDensity,
    PositionReport,
    RoleAssignment,
    RoundSummary,
    RoundUpdate,
    StateReport,
    StatusUpdate,
    TargetCloud,
    TaskClaim,
    TaskComplete,
    complex_bytes,
    encode,
    gateway_id,
    keys,
)
from qswarm_net.errors import ConfigError, InvalidStateError, JoinTimeoutError
from qswarm_net.links import ON_TIME_S, VirtualClockLoop
from qswarm_net.quantum import trace_distance
from qswarm_net.strategies import PositionParams, gamma_rule

if TYPE_CHECKING:
    from protocol import Envelope
    from qswarm_net.transport import Bus, MembershipEvent

__all__ = ["MEMBERSHIP", "REJECTED_INPUT", "Coordinator", "CoordinatorResult"]

REJECTED_INPUT: tuple[str, ...] = (
    "stale", "wrong_encoding", "non_member", "duplicate", "sender_mismatch",
    "members_refused", "quarantined", *PARTIAL_REFUSED,
)
"""The coordinator's counters of input it refused, by reason (`members_refused`: tokens
beyond `max_members`; `quarantined`: reports of an identity quarantined for equivocation,
in a secure swarm: coordinator.trust; `partial_*`: PartialDensity frames,
`coordinator.partials`)."""

MEMBERSHIP: tuple[str, ...] = ("unadmitted", "equivocations", "revoked")
"""The coordinator's counters of members it stopped waiting for, which are not bad input
(`unadmitted`: tokens that never reported within the admission rounds, e.g. a robot that
joined late or whose reports the link lost; in a secure swarm `equivocations`: identities
quarantined because their key showed up in two hands, `revoked`: members that left because
the deny list named them)."""

log = logging.getLogger("coordinator")

LATE_POLL_S = 0.25
"""Wall seconds between looks at a round's progress while it waits for late reports."""


@dataclass(slots=True)
class CoordinatorResult:
    """How a mission went.

    rounds: one RoundRecord per round (0..last) for a mission of up to 2 000 rounds; of a longer
    one the first 1 000 and the latest 1 000 (`RoundHistory`). rounds_run: every round finished;
    modelled_s: their modelled durations added up. initial_distance, final_distance: D_0 and D
    of the last round (None if no round ran). final_rho: the last rho_swarm (d, d). converged:
    the last round's distance that `stop_on` names fell below the tolerance. state_distance:
    the last round's psi-based D (None for a strategy without quantum states). reached: the
    first round whose score (`position_distance`) fell below the tolerance, as {"round",
    "modelled_s" (added up to it), "bytes_sent", "airtime_s"}, or None. members: robot ids
    alive at the end. counters:
    reports refused by the coordinator, by cause ("stale", "wrong_encoding", "non_member",
    "duplicate", "sender_mismatch"), "unadmitted" (members no longer waited for: a token that
    never reported) and "update_dropped".
    tasks: the announced tasks' tallies by id.
    """

    rounds: list[RoundRecord]
    initial_distance: float | None
    final_distance: float | None
    final_rho: NDArray[np.complex128] | None
    converged: bool
    members: frozenset[int]
    counters: dict[str, int] = field(default_factory=dict)
    tasks: dict[int, TaskTally] = field(default_factory=dict)
    rounds_run: int = 0
    modelled_s: float = 0.0
    state_distance: float | None = None
    reached: dict | None = None
    host_wait_s: float = 0.0
    """Loop seconds the rounds waited past their modelled deadline for the host (the slack):
    on a wall clock the model's time ran on meanwhile (0 on the model clock of one process)."""


@dataclass(frozen=True, slots=True)
class _Round:
    """One round's aggregate: D_k, the fresh report count, the member mask (first `size`
    slots), each member's gamma (in mask order), the model's next D (None without a model),
    the cloud (x, y, sigma), m, and the round's score (None without a fresh report)."""

    distance: float
    reports: int
    members: NDArray[np.bool_]
    gammas: NDArray[np.float64]
    predicted: float | None
    cloud: tuple[float, float, float]
    score: PositionScore | None
    partials: int = 0


def ascending(ids: NDArray[np.uint32], gammas: NDArray[np.float64]
              ) -> tuple[NDArray[np.uint32], NDArray[np.float64]]:
    """(ids, gammas) in ascending id order, as MixingUpdate sends them (a robot then finds
    its gamma by binary search)."""
    if ids.shape[0] < 2 or bool(np.all(ids[1:] > ids[:-1])):
        return ids, gammas
    order = np.argsort(ids, kind="stable")
    return ids[order], gammas[order]


class Coordinator:
    """Runs one mission of the A/B/C loop on `bus` (a bus opened with role "coordinator").

    `await run()` declares the coordinator's liveliness token (`announce`, unless the bus
    was opened announced), waits for the robots, sends MissionStart, runs rounds until the
    tolerance or the iteration limit, sends MissionComplete and returns a CoordinatorResult.
    `rounds` (a `RoundHistory`: every round's record up to 2 000 rounds, then the first
    and the latest 1 000, in bounded memory) grows as rounds finish; `wait_round(k,
    timeout)` waits for one; `on_round`, if
    set, is called with each record as a dict; `on_report`, if set, with (robot id, round)
    of each fresh report taken; `air`, if set, gives the (bytes, airtime s) spent on the air
    so far by every node the runner counts (default: this coordinator's own link), which
    each round's record keeps; `done` is set when `run` ends, however it ends. Bad input is
    counted in `counters`, never raised.

    A strategy without quantum states (`PositionParams`) takes PositionReports, steers by
    the reported positions (its gains, or, DECENTRALISED, only a round clock) and its D_k is
    the score's position-encoded one.
    """

    def __init__(self, bus: Bus, config: CoordinatorConfig, *,
                 backhaul: Bus | None = None) -> None:
        self.bus = bus
        self.backhaul = backhaul if backhaul is not None else bus
        """Gateway mode: the bus of the coordinator's end of the backhaul, which the sites'
        partials come in on (default `bus`, the radio)."""
        self.config = config
        self.params = config.strategy_params
        self._positions = isinstance(self.params, PositionParams)  # no quantum states
        self.report_kind = PositionReport if self._positions else StateReport
        self.encoding = Encoding.from_label(config.encoding)
        self.target_psi = target_state(config.encoding, config.target, config.arena)
        self.rho_target = np.outer(self.target_psi, self.target_psi.conj())
        self.table = ReportTable(self.encoding.dim)
        self.partials = PartialSum(config.gateways, self.encoding) if config.gateways else None
        """Gateway mode's sum of the round's PartialDensity frames (None without gateways)."""
        self._rule = gamma_rule(self.params) if config.gateways else None
        self.admission = Admission(config.admission_rounds)
        self.rounds = RoundHistory()
        self.counters: Counter[str] = Counter()
        self.tasks = TaskBook(config.tasks)
        self.snapshot = StateSnapshot(config.mission_id)
        self.done = asyncio.Event()
        self.listening = asyncio.Event()
        """Set once `run()` has subscribed to the reports and the task traffic."""
        self.rho_swarm: NDArray[np.complex128] | None = None
        self.result: CoordinatorResult | None = None
        self.on_round: Callable[[dict], None] | None = None
        self.on_report: Callable[[int, int], None] | None = None
        self.air: Callable[[], tuple[int, float]] | None = None
        self._reached: dict | None = None
        self._all_in = asyncio.Event()
        self._progress = asyncio.Event()
        self._collecting = False
        self._late = False  # past the round's wait, waiting for the late reports only
        self._round_stale = 0
        self._predicted: float | None = None  # D of the prediction made last round
        self._started = False
        self._report_bytes = report_bytes(self.encoding,
                                          None if self._positions else self.target_psi)
        self._timing: dict[int, GatewayTiming] = {}  # gateway mode, by robots
        self._update_bytes: dict[int, int] = {}
        self._resume: tuple[int, list[tuple]] | None = None
        self._host_wait = 0.0  # loop s waited past the rounds' deadlines (the slack)
        secure = getattr(bus, "authenticated", False)  # a bus with frame tags (or no bus)
        self.trust = TrustGate(config.max_members) if secure else None
        """A secure swarm's admission (coordinator.trust); None without frame tags."""
        self._joined = asyncio.Event()  # a robot became a member (secure swarms wait on it)
        self._revoked: set[int] = set()

    # -- public ---------------------------------------------------------------------------

    async def announce(self, *, timeout: float = 1.0) -> None:
        """Declare the coordinator's token, unless another coordinator is alive on the swarm.

        Idempotent. Raises ConfigError("swarm", ...) naming the swarm when another
        coordinator's token is alive (two coordinators on one swarm corrupt each other's
        rounds); `timeout` bounds the liveliness query, s.
        """
        bus = self.bus
        if bus.announced:
            return
        from qswarm_net.transport import coordinator_alive

        key = keys.alive_coordinator_key(bus.swarm)
        if await coordinator_alive(bus.session, timeout=timeout):
            raise ConfigError(
                "swarm", f"another coordinator is alive on swarm {bus.swarm!r} ({key}); "
                "stop it or choose another --swarm name")
        bus.announce()

    async def run(self) -> CoordinatorResult:
        """Run the mission; returns its result. Raises InvalidStateError if run twice,
        ConfigError if another coordinator is alive on the swarm (see `announce`)."""
        if self._started:
            raise InvalidStateError("a Coordinator runs one mission; make a new one")
        self._started = True
        bus = self.bus
        await self.announce()
        swarm = bus.swarm
        unwatch = bus.watch_members(self._on_member)
        trust = self.trust
        for robot_id in sorted(bus.members())[: self.config.max_members]:
            if trust is None or trust.token(robot_id, True):
                self.table.join(robot_id)
        intake = ((PartialDensity, self._on_partial) if self.partials is not None
                  else (self.report_kind, self._on_report))
        subs = [
            (self.backhaul if self.partials is not None else bus).subscribe(
                keys.family_pattern(swarm, "quantum"), intake[1], kinds=(intake[0],),
                batched=self.config.batched_intake),
            bus.subscribe(keys.family_pattern(swarm, "task"), self._on_task,
                          kinds=(TaskClaim, TaskComplete)),
        ]
        if trust is not None:  # a token admits nobody: a robot's tagged status does
            subs.append(bus.subscribe(keys.family_pattern(swarm, "status"), self._on_heard,
                                      kinds=(StatusUpdate,)))
        bus.declare_queryable(keys.state_key(swarm), self.snapshot.provide)
        # the MissionStart sent, byte for byte, for a recorder or observer that comes later
        bus.declare_queryable(keys.mission_start_key(swarm), lambda: bus.kept(MissionStart))
        self.listening.set()
        try:
            self.result = await self._mission()
            return self.result
        finally:
            unwatch()
            for sub in subs:
                sub.close()
            self._collecting = False
            self.done.set()
            self._progress.set()

    def resume(self, round_k: int, reports: list[tuple]) -> None:
        """Take over a mission under way at round `round_k` (replacing a coordinator that
        died): `run()` sends no MissionStart and collects round `round_k` first, with
        `reports` (robot id, amplitudes, x, y, proximity) of that round already received.
        The robots apply the round's update as the next one and go on."""
        if self._started:
            raise InvalidStateError("resume() must come before run()")
        self._resume = (int(round_k), list(reports))

    async def wait_round(self, k: int, timeout: float) -> RoundRecord:
        """The record of the k-th round (0: the first this coordinator ran) once it is
        finished.

        Raises TimeoutError if it is not finished within `timeout` seconds, or if the
        mission ended before it; IndexError if its record is no longer kept
        (`RoundHistory.record`).
        """
        async with asyncio.timeout(timeout):
            while self.rounds.finished <= k:
                if self.done.is_set():
                    raise TimeoutError(
                        f"the mission ended after {self.rounds.finished} rounds")
                await self._progress.wait()
        return self.rounds.record(k)

    def members(self) -> frozenset[int]:
        """The robots alive now (liveliness)."""
        return frozenset(int(i) for i in self.table.members())

    # -- input ----------------------------------------------------------------------------

    def _on_member(self, event: MembershipEvent) -> None:
        if event.role != "robot":
            return
        trust = self.trust
        admitted = trust is None or trust.token(event.node_id, event.joined)
        if event.joined and not admitted:
            return  # a token alone: wait for a tagged frame of the robot
        if event.joined:
            self._join(event.node_id)
        else:
            self.table.leave(event.node_id)
            if self._collecting and self._in():
                self._all_in.set()

    def _join(self, robot_id: int) -> None:
        table = self.table
        if table.slot_of(robot_id) is None and table.size >= self.config.max_members:
            self.counters["members_refused"] += 1  # a flood of tokens: the table is full
            return
        table.join(robot_id)
        self._joined.set()
        if self._collecting and self._in():
            self._all_in.set()

    def _on_heard(self, env: Envelope, key: str) -> None:
        """A robot's tagged StatusUpdate (secure swarms): with its token, it is a member."""
        trust = self.trust
        sender = env.sender
        if trust is not None and sender not in self._revoked and trust.heard(sender):
            slot = self.table.slot_of(sender)
            if slot is None or not self.table.member[slot]:
                self._join(sender)

    def _quarantine(self, robot_id: int, why: str) -> None:
        """Stop using `robot_id` for the rest of this incarnation (its key has two holders)
        and say so to the swarm."""
        trust = self.trust
        if trust is None or not trust.quarantine(robot_id, why):
            return
        self.counters["equivocations"] += 1
        sites = 0 if self.partials is None else self.partials.sites
        who = (f"gateway-{gateway_id(0) - robot_id}" if robot_id > gateway_id(sites)
               else f"robot {robot_id}")  # a gateway's partials are refused from now on
        log.warning("%s quarantined: %s", who, why)
        self.table.leave(robot_id)
        if self._collecting and self._in():
            self._all_in.set()
        self.bus.send(GlobalAlert(0, QUARANTINE_ALERT_CODE, f"{who} quarantined: equivocation"))

    def _police(self) -> None:
        """Between rounds: quarantine the keys the transport saw in two hands, and let the
        revoked robots go (secure swarms)."""
        if self.trust is None:
            return
        for robot_id in sorted(self.bus.equivocations()):
            if robot_id:
                self._quarantine(robot_id, "a second holder of its key")
        for robot_id in self.bus.revoked() - self._revoked:
            self._revoked.add(robot_id)
            self.counters["revoked"] += 1
            self.table.leave(robot_id)

    def _on_report(self, env: Envelope, key: str) -> None:
        report: StateReport | PositionReport = env.message  # type: ignore[assignment]
        sender = env.sender
        if not key.endswith(f"/{sender}"):
            self.counters["sender_mismatch"] += 1
            return
        amplitudes = None if self._positions else report.amplitudes  # type: ignore[union-attr]
        if amplitudes is not None and report.encoding is not self.encoding:  # type: ignore[union-attr]
            self.counters["wrong_encoding"] += 1
            return
        table = self.table
        slot = table.slot_of(sender)
        if slot is None or not table.member[slot]:
            trust = self.trust
            quarantined = trust is not None and sender in trust.quarantined
            self.counters["quarantined" if quarantined else "non_member"] += 1
            return
        if not self._collecting or report.round != table.round_k:
            self.counters["stale"] += 1
            self._round_stale += 1
            return
        if not table.store(slot, report.round, amplitudes, report.x, report.y,
                           report.proximity):
            self.counters["duplicate"] += 1
            if self.trust is not None and not table.same_report(slot, report.amplitudes,
                                                                report.x, report.y,
                                                                report.proximity):
                self._quarantine(sender, f"two reports of round {report.round}")
            return
        if self.on_report is not None:
            self.on_report(sender, report.round)
        if self._in():
            self._all_in.set()

    def _on_partial(self, env: Envelope, key: str) -> None:
        """Gateway mode: a site's PartialDensity, checked (`PartialSum.check`), its reporters
        marked as reported and its sums added."""
        m: PartialDensity = env.message  # type: ignore[assignment]
        partials, table = self.partials, self.table
        assert partials is not None
        if self.trust is not None and env.sender in self.trust.quarantined:
            self.counters["quarantined"] += 1  # a gateway whose key is in two hands
            return
        reason = partials.check(m, env.sender, key, collecting=self._collecting)
        slots = table.slots_of(m.reporters) if reason is None else None
        if slots is not None:
            known = slots[slots >= 0]
            if known.shape[0] and (bool(table.got[known].any())
                                   or np.unique(known).shape[0] != known.shape[0]):
                reason = "partial_overlap"
        if reason is not None:
            partials.refuse(reason)
            self.counters[reason] += 1
            if reason == "partial_stale":
                self._round_stale += 1
            return
        assert slots is not None
        partials.add(m)
        if (slots < 0).any():
            self.counters["non_member"] += int(np.count_nonzero(slots < 0))
        table.store_covered(slots[slots >= 0], m.round)
        if self._in():
            self._all_in.set()

    def _take_reports(self, k: int, reports: list[tuple]) -> None:
        table = self.table
        for robot_id, amplitudes, x, y, proximity in reports:
            slot = table.slot_of(int(robot_id))
            if slot is not None and table.member[slot]:
                table.store(slot, k, np.asarray(amplitudes, dtype=np.complex128), x, y,
                            proximity)

    def _on_task(self, env: Envelope, key: str) -> None:
        self.tasks.on_message(env.sender, env.message)  # type: ignore[arg-type]

    # -- the mission ------------------------------------------------------------------------

    async def _mission(self) -> CoordinatorResult:
        cfg = self.config
        bus = self.bus
        loop = asyncio.get_running_loop()
        if not await self._wait_for_robots(cfg.expected_robots, initial=True):
            return self._finish(converged=False)
        k = 0 if self._resume is None else self._resume[0]
        self._start_round(k, None)
        # wall time: the loop's own, but on a model clock (which leaves out what the host
        # spent) the wall clock's
        model_clock = isinstance(loop, VirtualClockLoop)
        t_prev = loop.time()
        wall_prev = time.monotonic() if model_clock else t_prev
        if self._resume is None:
            await bus.publish(MissionStart(cfg.mission_id, float(cfg.target[0]),
                                           float(cfg.target[1])), keep=True)
            for task in self.tasks.announcements():
                await bus.publish(task)
            for robot_id, role in cfg.role_assignments():
                await bus.publish(RoleAssignment(robot_id, role))
        else:
            self._take_reports(k, self._resume[1])
        converged = False
        silent = 0  # rounds in a row without a report
        while True:
            deadline = self._deadline(int(np.count_nonzero(self.table.expected)))
            collect_from = loop.time()
            await self._collect(self._wall_wait(deadline))
            waited = loop.time() - collect_from - bus.link.modelled_to_real(deadline)
            if waited > ON_TIME_S:
                self._host_wait += waited
            self._police()
            self._collecting = False
            result = self._aggregate()
            missing = self.table.missing()
            unadmitted = self.admission.end_round(self.table)
            if unadmitted:  # tokens without a report: no longer waited for
                self.counters["unadmitted"] += unadmitted
            now = loop.time()
            wall_now = time.monotonic() if model_clock else now
            elapsed, wall = now - t_prev, wall_now - wall_prev
            t_prev, wall_prev = now, wall_now
            record = self._record(k, result, missing=missing, wall=wall, elapsed=elapsed,
                                  deadline=deadline)
            self._round_stale = 0
            self._predicted = result.predicted
            converged = self._below(record)
            silent = 0 if result.reports else silent + 1
            abandoned = 0 < self.config.silent_rounds <= silent
            if abandoned:
                log.warning("no robot has reported for %d rounds; ending the mission", silent)
            last = converged or abandoned or k >= cfg.iterations
            addressed = result.members
            ids, gammas = ascending(self.table.ids[: addressed.shape[0]][addressed],
                                    result.gammas)
            if not last:
                self._start_round(k + 1, addressed)  # a fast robot may answer while we send
            self.rounds.append(record)
            self.snapshot.update(round=k, trace_distance=result.distance, members=ids.tolist(),
                                 rho=self.rho_swarm, done=last)
            self._progress.set()
            self._progress = asyncio.Event()
            self._notify(record)
            distance = min(max(result.distance, 0.0), 1.0)  # rounding can leave [0, 1] by 1e-16
            summary = RoundSummary(k, distance, result.reports, missing)
            if last:
                await bus.publish(summary)
                break
            if self._rule is not None:
                await bus.publish(summary)
                if not await bus.publish(self.round_update(k, distance, result.cloud)):
                    self.counters["update_dropped"] += 1
            else:
                await self._send_updates(k, ids, gammas, result.cloud, first=summary)
            k += 1
            if not self.table.members().size and not await self._wait_for_robots(1, initial=False):
                break
        complete = MissionComplete(cfg.mission_id, converged)
        await bus.publish(complete)
        result = self._finish(converged=converged)  # the members at the end, as it ended
        await self._repeat_complete(complete)
        return result

    async def _repeat_complete(self, message: MissionComplete) -> None:
        """Say MissionComplete `complete_repeats` more times, a round's wait (for one robot)
        apart, while any robot is still a member: a robot that lost the single copy would
        otherwise run on, waiting for rounds that never come. Robots that are done ignore a
        repeat; across processes their tokens go as their processes end. None on the ideal
        link (nothing is lost)."""
        bus, cfg = self.bus, self.config
        if bus.link.is_ideal or not cfg.complete_repeats:
            return
        interval = bus.link.modelled_to_real(self._deadline(1)) + cfg.slack_s
        for _ in range(cfg.complete_repeats):
            await asyncio.sleep(interval)
            if not self.table.members().size:
                return
            await bus.publish(message)

    async def _wait_for_robots(self, count: int, *, initial: bool) -> bool:
        """Wait up to the join timeout for `count` robots. At the start a mission needs
        every expected robot (JoinTimeoutError, naming how many came, otherwise); later
        it goes on with whoever is there (False if nobody is)."""
        timeout = self.config.join_timeout_s
        try:
            if self.trust is None:
                await self.bus.wait_members(count, timeout=timeout, stall=initial)
            else:  # members, not tokens: each needs a tagged frame too
                await self._wait_admitted(count, timeout, stall=initial)
            return True
        except TimeoutError:
            pass
        joined = len(self.bus.members()) if self.trust is None else self.table.members().size
        if initial:
            raise JoinTimeoutError(joined, count, timeout)
        if joined:
            return True
        log.warning("every robot left; ending the mission")
        return False

    async def _wait_admitted(self, count: int, timeout: float, *, stall: bool) -> None:
        """Until `count` robots are members (a secure swarm's admission): TimeoutError
        after `timeout` s, or with `stall` once none has been admitted for `timeout` s."""
        members = self.table.members
        async with asyncio.timeout(timeout) as deadline:
            while members().size < count:
                before = members().size
                self._joined.clear()
                await self._joined.wait()
                if stall and members().size > before:
                    deadline.reschedule(asyncio.get_running_loop().time() + timeout)

    def _start_round(self, k: int, addressed: NDArray[np.bool_] | None) -> None:
        self.table.start_round(k, self.admission.expected(self.table, addressed))
        if self.partials is not None:
            self.partials.start_round(k)
        self._all_in.clear()
        self._collecting = True

    def _in(self) -> bool:
        """Every awaited report is in: all of them, or past the wait, every due one; in
        gateway mode, or every site's partial (a site sends one a round: no more can come)."""
        table, partials = self.table, self.partials
        return (table.waiting <= 0 or (self._late and table.due <= 0)
                or (partials is not None and partials.partials >= partials.sites))

    async def _collect(self, wait_s: float) -> None:
        if self.table.waiting <= 0:
            return
        try:
            async with asyncio.timeout(wait_s):
                await self._all_in.wait()
            return
        except TimeoutError:
            pass
        if self._waits_for_late():
            await self._collect_late()

    def _waits_for_late(self) -> bool:
        """Whether a round past its wait waits for its late reports (CoordinatorConfig.stall_s:
        on the ideal link nothing is lost, and every wait is host time)."""
        cfg = self.config
        return cfg.stall_s > 0 and cfg.deadline_s is None and self.bus.link.is_ideal

    async def _collect_late(self) -> None:
        """Wait for the due reports (members that reported last round, alive) until all are
        in, or none of the awaited reports has come for `stall_s` wall seconds."""
        table = self.table
        loop = asyncio.get_running_loop()
        stall = self.config.stall_s
        self._late = True
        try:
            left, quiet_since = table.waiting, loop.time()
            while table.due > 0:
                now = loop.time()
                if table.waiting != left:
                    left, quiet_since = table.waiting, now
                remaining = quiet_since + stall - now
                if remaining <= ON_TIME_S:
                    log.warning("round %d: %d reports due, none for %g s; closing it",
                                table.round_k, table.due, stall)
                    return
                try:
                    async with asyncio.timeout(min(remaining, LATE_POLL_S)):
                        await self._all_in.wait()
                except TimeoutError:
                    pass
        finally:
            self._late = False

    def _record(self, k: int, result: _Round, *, missing: int, wall: float, elapsed: float,
                deadline: float) -> RoundRecord:
        """Round k's record, with its score and the air spent so far; notes the first round
        whose score is below the tolerance (`CoordinatorResult.reached`)."""
        score = result.score
        air_bytes, air_s = self._air()
        record = RoundRecord(
            round=k, trace_distance=result.distance, predicted_distance=self._predicted,
            reports=result.reports, missing=missing, stale=self._round_stale, wall_s=wall,
            modelled_s=self._modelled_round(k, elapsed), deadline_s=deadline,
            position_distance=None if score is None else score.distance,
            mean_distance_m=None if score is None else score.mean_m,
            p90_distance_m=None if score is None else score.p90_m,
            bytes_sent=air_bytes, airtime_s=air_s, partials=result.partials,
        )
        if (self._reached is None and score is not None
                and score.distance < self.config.tolerance):
            self._reached = {"round": k,
                             "modelled_s": self.rounds.modelled_s + record.modelled_s,
                             "bytes_sent": air_bytes, "airtime_s": air_s}
        return record

    def _below(self, record: RoundRecord) -> bool:
        """Whether the round ends the mission: a fresh report, and the distance `stop_on`
        names below the tolerance."""
        if not record.reports:
            return False
        if self.config.stop_on == "score":
            return (record.position_distance is not None
                    and record.position_distance < self.config.tolerance)
        return record.trace_distance < self.config.tolerance

    def _air(self) -> tuple[int, float]:
        """(bytes, airtime s) on the air so far: the runner's count, or this node's own."""
        if self.air is not None:
            bytes_sent, airtime_s = self.air()
            return int(bytes_sent), float(airtime_s)
        stats = self.bus.link_stats
        return int(stats.bytes_sent), float(stats.airtime_s)

    def _aggregate(self) -> _Round:
        """The round's score, then rho_swarm of the fresh reports and the round's plan
        (`plan_round`) for every member, and the cloud; for a strategy without quantum
        states, its plan from the positions (`_aggregate_positions`)."""
        from qswarm_net.quantum import swarm_density

        table = self.table
        n = table.size
        fresh = table.fresh()
        reports = int(np.count_nonzero(fresh))
        cfg = self.config
        score = position_score(self.encoding, table.xy[:n][fresh], table.proximity[:n][fresh],
                               arena=cfg.arena, target=cfg.target, rho_target=self.rho_target)
        if self._positions:
            return self._aggregate_positions(fresh, reports, score)
        if self.partials is not None:
            return self._aggregate_partials(reports)
        if reports:
            self.rho_swarm = swarm_density(table.amps[:n][fresh])
        elif self.rho_swarm is None:
            d = self.encoding.dim
            self.rho_swarm = np.eye(d, dtype=np.complex128) / d  # nothing known yet
        members = table.member[:n].copy()
        # F_i from each member's last report; rho_swarm holds the fresh reports alike
        weights = fresh[members] / reports if reports else None
        plan = plan_round(self.params, self.rho_swarm, self.rho_target, self.target_psi,
                          table.amps[:n][members], weights=weights,
                          known=table.answered[:n][members] >= 0)
        cx, cy = estimate_target(self.config.target, table.xy[:n][fresh],
                                 table.proximity[:n][fresh], sighting=self.config.sighting,
                                 prior_weight=self.config.target_prior_weight)
        cloud = (float(cx), float(cy), float(self.params.cloud_sigma(plan.distance)))
        return _Round(plan.distance, reports, members, plan.gammas, plan.predicted, cloud,
                      score)

    def _aggregate_partials(self, reports: int) -> _Round:
        """Gateway mode: rho_swarm, the score and the cloud from the sum of the round's
        partials; no gammas (each robot computes its own from the RoundUpdate). The
        model's prediction made last round is completed now, one round late, from the
        gammas the partials sum for it (`PartialSum.late_rate`)."""
        from coordinator.scoring import PositionScore

        partials, cfg = self.partials, self.config
        assert partials is not None
        rho_prev = self.rho_swarm
        rate = partials.late_rate()
        self._predicted = (None if rho_prev is None or rate is None else float(trace_distance(
            self.params.predict(rho_prev, self.rho_target, rate=rate), self.rho_target)))
        rho = partials.rho()
        if rho is not None:
            self.rho_swarm = rho
        elif self.rho_swarm is None:
            d = self.encoding.dim
            self.rho_swarm = np.eye(d, dtype=np.complex128) / d  # nothing known yet
        distance = min(max(float(trace_distance(self.rho_swarm, self.rho_target)), 0.0), 1.0)
        score_rho = partials.score_rho()
        score = None
        if score_rho is not None:
            pd = min(max(float(trace_distance(score_rho, self.rho_target)), 0.0), 1.0)
            score = PositionScore(pd, partials.metres / partials.weight, None,  # type: ignore[arg-type]
                                  score_rho)
        members = self.table.member[: self.table.size].copy()
        cx, cy = partials.cloud_centre(cfg.target, cfg.target_prior_weight)
        cloud = (float(cx), float(cy), float(self.params.cloud_sigma(distance)))
        gammas = np.zeros(int(np.count_nonzero(members)))
        return _Round(distance, round(partials.weight), members, gammas, None, cloud,
                      score, partials.partials)

    def round_update(self, k: int, distance: float, cloud: tuple[float, float, float]
                     ) -> RoundUpdate:
        """Round k's RoundUpdate (gateway mode): D_k, psi_T, the swarm's fidelity, the
        strategy's rule, the cloud; `unheard` the members never heard from, `excluded`
        the robots known that are no longer members."""
        table, rule = self.table, self._rule
        assert rule is not None and self.rho_swarm is not None
        n = table.size
        member = table.member[:n]
        ids = table.ids[:n]
        t = self.target_psi
        fidelity = min(max(float(np.real(t.conj() @ self.rho_swarm @ t)), 0.0), 1.0)
        unheard = np.sort(ids[member & (table.answered[:n] < 0)])
        excluded = np.sort(ids[~member])
        return RoundUpdate(k, distance, complex_bytes(t), fidelity, *rule, *cloud, unheard,
                           excluded)

    def _aggregate_positions(self, fresh: NDArray[np.bool_], reports: int,
                             score: PositionScore | None) -> _Round:
        """A strategy without quantum states: rho_swarm is the position-encoded swarm state
        (D_k the score's), and the round's gains and cloud come from each member's last
        position (`plan_positions`)."""
        table, cfg = self.table, self.config
        n = table.size
        if score is not None:
            self.rho_swarm = score.rho
        elif self.rho_swarm is None:
            d = self.encoding.dim
            self.rho_swarm = np.eye(d, dtype=np.complex128) / d  # nothing known yet
        distance = min(max(float(trace_distance(self.rho_swarm, self.rho_target)), 0.0), 1.0)
        members = table.member[:n].copy()
        cx, cy = estimate_target(cfg.target, table.xy[:n][fresh], table.proximity[:n][fresh],
                                 sighting=cfg.sighting, prior_weight=cfg.target_prior_weight)
        plan = plan_positions(self.params, table.xy[:n][members],  # type: ignore[arg-type]
                              table.answered[:n][members] >= 0, (cx, cy))
        cloud = (float(cx), float(cy), plan.sigma)
        return _Round(distance, reports, members, plan.gains, None, cloud, score)

    async def _send_updates(self, k: int, ids: NDArray[np.uint32], gammas: NDArray[np.float64],
                            cloud: tuple[float, float, float], *, first: RoundSummary) -> None:
        """Send `first` (the round's summary), the round's updates and its target cloud, in
        that order. One after the other: each waits for the radio; on a shared channel, whose
        service queues the coordinator's radio in modelled time, all at once (waiting for
        each answer would space them by the channel's lag, times the time scale)."""
        bus = self.bus
        target = self.target_psi
        sends: list[tuple[object, int | None]] = [(first, None)]
        if self._positions and self.params.DECENTRALISED:
            # the robots steer themselves: the round's clock, without gains or cloud
            none = np.zeros(0, dtype=np.uint32)
            sends.append((MixingUpdate(k, target, none, np.zeros(0)), None))
        elif self.config.broadcast:
            for lo in range(0, ids.shape[0], MAX_MIXING_ROBOTS):
                hi = lo + MAX_MIXING_ROBOTS
                sends.append((MixingUpdate(k, target, ids[lo:hi], gammas[lo:hi]), None))
        else:
            for robot_id, gamma in zip(ids.tolist(), gammas.tolist(), strict=True):
                sends.append((MixingUpdate(k, target, np.array([robot_id], dtype=np.uint32),
                                           np.array([gamma])), robot_id))
        if not (self._positions and self.params.DECENTRALISED):
            sends.append((TargetCloud(k, *cloud), None))
        if getattr(bus, "remote_radio", False):
            sent = await asyncio.gather(*(bus.publish(m, to=to) for m, to in sends))
        else:
            sent = [await bus.publish(m, to=to) for m, to in sends]
        dropped = sum(1 for (m, _), ok in zip(sends, sent, strict=True)
                      if not ok and type(m) is MixingUpdate)
        if dropped:
            self.counters["update_dropped"] += dropped

    def _notify(self, record: RoundRecord) -> None:
        if self.on_round is None:
            return
        try:
            self.on_round(record.as_dict())
        except Exception:
            log.exception("the on_round callback failed on round %d", record.round)

    # -- timing ---------------------------------------------------------------------------

    def _modelled_round(self, k: int, loop_s: float) -> float:
        """Round k's modelled duration: its link time (loop time x time scale) and, after
        round 0, the robots' motion step, unless a paced step already took its wall time."""
        cfg = self.config
        step = cfg.step_s if k > 0 and not cfg.paced else 0.0
        return self.bus.link.real_to_modelled(loop_s) + step

    def _deadline(self, robots: int) -> float:
        """The round's deadline in modelled seconds (paced, the motion step included)."""
        step = self.config.step_s if self.config.paced and self.table.round_k > 0 else 0.0
        if self.config.deadline_s is not None:
            return self.config.deadline_s + step
        if self.partials is not None:  # gateway mode: one RoundUpdate; a partial a site
            timing = self._timing.get(robots)
            if timing is None:
                timing = self._timing[robots] = gateway_timing(
                    self.bus.link, self.backhaul.link, robots, self.partials.sites,
                    encoding=self.encoding, target_psi=self.target_psi)
            return step + timing.deadline
        broadcast = self.config.broadcast
        update_bytes = self._mixing_bytes(robots if broadcast else 1)
        updates = (1 if broadcast else max(robots, 1)) + 2  # + RoundSummary + TargetCloud
        return step + round_deadline(self.bus.link, robots, report_bytes=self._report_bytes,
                                     update_bytes=update_bytes, updates=updates)

    def _wall_wait(self, deadline_s: float) -> float:
        cfg = self.config
        robots = int(np.count_nonzero(self.table.expected))
        wait = self.bus.link.modelled_to_real(deadline_s)
        return wait + cfg.slack_s + cfg.slack_per_robot_s * robots

    def _mixing_bytes(self, robots: int) -> int:
        n = min(max(robots, 1), MAX_MIXING_ROBOTS)
        size = self._update_bytes.get(n)
        if size is None:
            msg = MixingUpdate(0, self.target_psi, np.arange(1, n + 1, dtype=np.uint32),
                               np.full(n, 0.5))
            size = self._update_bytes[n] = len(encode(msg, 0, 0, time.time_ns()))
        return size * (-(-max(robots, 1) // MAX_MIXING_ROBOTS))

    # -- the end --------------------------------------------------------------------------

    def result_so_far(self) -> CoordinatorResult:
        """The result of the rounds finished so far (a mission that was interrupted)."""
        last = self.rounds[-1] if self.rounds else None
        return self._finish(converged=last is not None and self._below(last))

    def _finish(self, *, converged: bool) -> CoordinatorResult:
        rounds = list(self.rounds)
        return CoordinatorResult(
            rounds=rounds,
            initial_distance=rounds[0].trace_distance if rounds else None,
            final_distance=rounds[-1].trace_distance if rounds else None,
            rounds_run=self.rounds.finished,
            modelled_s=self.rounds.modelled_s,
            host_wait_s=self._host_wait,
            final_rho=None if self.rho_swarm is None else self.rho_swarm.copy(),
            converged=converged,
            state_distance=(rounds[-1].trace_distance if rounds and not self._positions
                            else None),
            reached=None if self._reached is None else dict(self._reached),
            members=self.members(),
            counters=dict(self.counters),
            tasks=dict(self.tasks.tasks),
        )

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"Coordinator(swarm={self.bus.swarm!r}, rounds={self.rounds.finished})"

