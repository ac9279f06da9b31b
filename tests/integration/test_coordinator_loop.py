"""The coordinator over real Zenoh on loopback, with scripted robots (test doubles).

A scripted robot answers MissionStart with StateReport(0) and every MixingUpdate that
addresses it with StateReport(k + 1), computed with `mix_states` — exactly what the offline
model does, so a networked run must reproduce `simulate` up to the wire's float32 precision.
"""

from __future__ import annotations

import asyncio
from contextlib import asynccontextmanager

import msgpack
import numpy as np
import pytest

from coordinator import (
    Coordinator,
    CoordinatorConfig,
    simulate,
    strategy_params,
    target_state,
)
from protocol import (
    Encoding,
    MissionComplete,
    MissionStart,
    MixingUpdate,
    Role,
    RoleAssignment,
    RoundSummary,
    StateReport,
    TargetCloud,
    TaskAnnounce,
    TaskClaim,
    keys,
)
from qswarm_net.quantum import mix_states
from qswarm_net.transport import SessionConfig, open_session

from testkit import collect, free_port

pytestmark = [pytest.mark.asyncio, pytest.mark.timeout(60)]

ARENA = (10.0, 10.0)
TARGET = (8.0, 6.0)


def seeded_states(seed: int, n: int, d: int = 8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    psi = np.abs(rng.normal(size=(n, d))) + 0.05  # real, positive, like position encodings
    return psi / np.linalg.norm(psi, axis=1, keepdims=True)


@asynccontextmanager
async def swarm_session(swarm: str):
    port = free_port()
    async with open_session(SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{port}",))) as s:
        yield s


class ScriptedRobot:
    """A robot double: reports its psi, applies each MixingUpdate with mix_states."""

    def __init__(self, session, robot_id: int, psi: np.ndarray, *,
                 encoding: Encoding = Encoding.PLANE_S) -> None:
        self.id = robot_id
        self.psi = psi
        self.encoding = encoding
        self.last = -1
        self.silent = False
        self.delay_s = 0.0  # a slow robot (a busy host): each report that much later
        self.silent_from: int | None = None  # alive, but no report from this round on
        self.update_keys: list[str] = []
        self.clouds: list[TargetCloud] = []
        self.bus = session.open_bus(robot_id, announce=False)
        swarm = session.swarm
        self.bus.subscribe(keys.global_key(swarm), self._on_start, kinds=(MissionStart,))
        for key in (keys.update_key(swarm, robot_id), keys.update_key(swarm, None)):
            self.bus.subscribe(key, self._on_update, kinds=(MixingUpdate, TargetCloud))
        self.bus.announce()  # a member only once it can hear the mission

    async def _on_start(self, env, key) -> None:
        await self._report(0)

    async def _on_update(self, env, key) -> None:
        msg = env.message
        if isinstance(msg, TargetCloud):
            self.clouds.append(msg)
            return
        gamma = msg.gamma_for(self.id)
        if gamma is None or msg.round <= self.last:
            return
        self.last = msg.round
        self.update_keys.append(key)
        self.psi = mix_states(self.psi, gamma, msg.target)
        await self._report(msg.round + 1)

    async def _report(self, k: int) -> None:
        if self.delay_s:
            await asyncio.sleep(self.delay_s)
        if self.silent_from is not None and k >= self.silent_from:
            return
        if not self.silent:
            await self.bus.publish(StateReport(k, self.encoding, self.psi, 1.0, 2.0, 0.5))


def _message(env, key):
    """What the collectors keep of each envelope heard."""
    return env.message


def mission_config(n: int, **changes) -> CoordinatorConfig:
    """A cptp mission of n robots toward TARGET with no tolerance and 10 s timeouts,
    but for `changes`."""
    options = {"strategy": "cptp", "tolerance": 0.0, "target": TARGET, "expected_robots": n,
               "join_timeout_s": 10.0, "deadline_s": 10.0}
    return CoordinatorConfig(**{**options, **changes})


async def run_mission(session, robots: list[ScriptedRobot], config: CoordinatorConfig):
    """Start a coordinator on `session` for the (already started) `robots`."""
    bus = session.open_bus(0, role="coordinator")
    coordinator = Coordinator(bus, config)
    task = asyncio.create_task(coordinator.run())
    return coordinator, task


@pytest.mark.parametrize("broadcast", [True, False], ids=["broadcast", "per-robot"])
async def test_networked_loop_reproduces_the_offline_model(broadcast):
    n, iterations = 6, 12
    psis = seeded_states(1, n)
    params = strategy_params("hybrid")
    async with swarm_session(f"coord-loop-{int(broadcast)}") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        observer = session.open_bus(500, role=None)
        summaries = collect(observer, keys.robot_key(session.swarm, "quantum", 0),
                            (RoundSummary,), keep=_message)
        complete = collect(observer, keys.global_key(session.swarm),
                           (MissionComplete,), keep=_message)
        cfg = mission_config(n, strategy="hybrid", params=params, iterations=iterations,
                             arena=ARENA, broadcast=broadcast)
        _, task = await run_mission(session, robots, cfg)
        result = await asyncio.wait_for(task, 30)
        await complete.wait_until(lambda items: len(items) == 1, timeout=10.0)
        await summaries.wait_until(lambda items: len(items) == iterations + 1, timeout=10.0)

    offline = simulate(psis, target_state("plane+s", TARGET, ARENA), "hybrid", params, iterations)
    ours = [r.trace_distance for r in result.rounds]
    np.testing.assert_allclose(ours, [r.trace_distance for r in offline], atol=2e-5)
    predicted = [r.predicted_distance for r in result.rounds[1:]]
    np.testing.assert_allclose(predicted, [r.predicted_distance for r in offline[1:]], atol=2e-5)
    assert all(r.reports == n and r.missing == 0 and r.stale == 0 for r in result.rounds)
    assert ours[-1] < 0.5 * ours[0]
    assert result.initial_distance == ours[0] and result.final_distance == ours[-1]
    assert result.members == frozenset(range(1, n + 1))
    assert result.counters == {}
    assert complete.items[0].success is False  # tolerance 0 cannot be met
    assert [s.round for s in summaries.items] == list(range(iterations + 1))
    assert [s.reports for s in summaries.items] == [n] * (iterations + 1)
    for robot in robots:
        assert len(robot.update_keys) == iterations
        suffix = "update/all" if broadcast else f"update/{robot.id}"
        assert all(k.endswith(suffix) for k in robot.update_keys), robot.update_keys
        assert [c.round for c in robot.clouds] == list(range(iterations))
    # the cloud shrinks with the distance: sigma = sigma_0 * D_k
    sigmas = [c.sigma for c in robots[0].clouds]
    np.testing.assert_allclose(sigmas, [params.sigma_0 * d for d in ours[:-1]], rtol=1e-6)


async def test_cptp_converges_to_the_tolerance_and_says_so():
    n = 5
    psis = seeded_states(2, n)
    async with swarm_session("coord-cptp") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        observer = session.open_bus(500, role=None)
        complete = collect(observer, keys.global_key(session.swarm),
                           (MissionComplete,), keep=_message)
        cfg = mission_config(n, iterations=60, tolerance=1e-3)
        coordinator, task = await run_mission(session, robots, cfg)
        result = await asyncio.wait_for(task, 30)
        await complete.wait_until(lambda items: len(items) == 1, timeout=10.0)
    assert result.converged and complete.items[0].success is True
    assert result.final_distance < 1e-3 <= result.rounds[-2].trace_distance
    assert len(result.rounds) < 61
    assert coordinator.done.is_set()
    assert result.final_rho.shape == (8, 8)


async def test_a_silent_robot_is_missing_and_the_others_carry_on():
    n = 4
    psis = seeded_states(3, n)
    async with swarm_session("coord-silent") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        cfg = mission_config(n, iterations=8, deadline_s=0.25, slack_s=0.05)
        coordinator, task = await run_mission(session, robots, cfg)
        await coordinator.wait_round(2, timeout=10)
        robots[0].silent = True  # still alive, no more reports from round 3 on
        result = await asyncio.wait_for(task, 30)
    late = result.rounds[4:]
    assert all(r.reports == n - 1 and r.missing == 1 for r in late)
    assert result.members == frozenset(range(1, n + 1))  # silent, not gone
    d = [r.trace_distance for r in result.rounds]
    assert d[-1] < d[3]  # the others still converge
    assert robots[0].last == 8 - 1  # it still got every update (it is a member)


@pytest.mark.parametrize("stall_s", [10.0, 0.0])
async def test_on_the_ideal_link_a_round_waits_for_reports_that_are_only_late(stall_s):
    """Nothing is lost on the ideal link: a member that reported last round and is slow this
    round (a busy host) is waited for past the round's wall wait, so every round has every
    report. The wait is 0 here (no slack), so a robot 0.2 s slow is always late; with
    stall_s 0 (no waiting for late reports) its report misses every round."""
    n = 3
    psis = seeded_states(8, n)
    async with swarm_session(f"coord-late{int(stall_s)}") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        robots[0].delay_s = 0.2
        cfg = mission_config(n, iterations=3, deadline_s=None, slack_s=0.0,
                             slack_per_robot_s=0.0, stall_s=stall_s)
        _, task = await run_mission(session, robots, cfg)
        result = await asyncio.wait_for(task, 30)
    assert len(result.rounds) == 4
    if stall_s:
        assert all(r.reports == n and r.missing == 0 for r in result.rounds)
        assert result.counters.get("stale", 0) == 0
    else:
        assert all(r.missing >= 1 for r in result.rounds)


async def test_on_the_ideal_link_a_robot_that_stops_reporting_stalls_one_round_at_most():
    """A member alive but silent (it hangs, or stopped): the round it falls silent in closes
    once no awaited report has come for stall_s; from then on it has missed its last round
    and is awaited only for the round's wait, and the others carry on."""
    n = 3
    psis = seeded_states(9, n)
    async with swarm_session("coord-stall") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        robots[0].silent_from = 3
        cfg = mission_config(n, iterations=6, deadline_s=None, slack_s=0.05, stall_s=0.5)
        _, task = await run_mission(session, robots, cfg)
        result = await asyncio.wait_for(task, 30)
    assert len(result.rounds) == 7
    assert all(r.reports == n and r.missing == 0 for r in result.rounds[:3])
    assert all(r.reports == n - 1 and r.missing == 1 for r in result.rounds[3:])
    assert result.members == frozenset(range(1, n + 1))


@pytest.mark.parametrize(("link", "copies"), [("wifi", 3), ("ideal", 1)])
async def test_mission_complete_is_repeated_on_a_lossy_link_while_robots_are_members(
        link, copies):
    """A robot that lost the one MissionComplete would run on: on a link that can lose
    frames the coordinator says it `complete_repeats` more times while robots are members
    (these stay); on the ideal link, which loses nothing, once."""
    from qswarm_net.links import profile

    n = 2
    psis = seeded_states(10, n)
    async with swarm_session(f"coord-complete-{link}") as session:
        for i in range(n):  # members until the session closes
            ScriptedRobot(session, i + 1, psis[i])
        observer = session.open_bus(500, role=None)
        complete = collect(observer, keys.global_key(session.swarm),
                           (MissionComplete,), keep=_message)
        bus = session.open_bus(0, role="coordinator", link=profile(link))
        coordinator = Coordinator(bus, mission_config(n, iterations=1, deadline_s=None,
                                                      complete_repeats=2))
        result = await asyncio.wait_for(coordinator.run(), 30)
        await complete.wait_until(lambda items: len(items) >= copies, timeout=10.0)
        await observer.aclose()  # what else it would hear comes after the mission's end
    assert len(result.rounds) == 2
    assert len(complete.items) == copies
    assert all(m.mission_id == coordinator.config.mission_id for m in complete.items)


async def test_a_robot_whose_token_goes_is_dropped_from_the_members():
    n = 4
    psis = seeded_states(4, n)
    async with swarm_session("coord-leave") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        cfg = mission_config(n, iterations=40, deadline_s=2.0, slack_s=0.05)
        coordinator, task = await run_mission(session, robots, cfg)
        await coordinator.wait_round(1, timeout=10)
        await robots[1].bus.aclose()  # a crash looks the same: no goodbye
        k = 2
        while 2 in coordinator.members():
            await coordinator.wait_round(k, timeout=10)
            k += 1
        gone_at = len(coordinator.rounds)
        await coordinator.wait_round(gone_at + 1, timeout=10)
        after = coordinator.rounds[gone_at + 1]
        assert after.reports == n - 1 and after.missing == 0
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
    assert coordinator.members() == frozenset({1, 3, 4})
    assert coordinator.done.is_set()


async def test_a_late_joiner_gets_the_next_update_and_reports():
    n = 3
    psis = seeded_states(5, n + 1)
    async with swarm_session("coord-late") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        cfg = mission_config(n, strategy="hybrid", iterations=40, deadline_s=2.0, slack_s=0.05)
        coordinator, task = await run_mission(session, robots, cfg)
        await coordinator.wait_round(1, timeout=10)
        late = ScriptedRobot(session, 9, psis[n])
        k = 2
        while not late.last >= 0:
            await coordinator.wait_round(k, timeout=10)
            k += 1
        first = late.last + 1  # the round it reported in
        record = await coordinator.wait_round(first, timeout=10)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
    assert record.reports == n + 1
    assert all(r.reports == n for r in coordinator.rounds[:2])
    assert 9 in coordinator.members()


async def test_garbage_and_bad_reports_are_counted_and_change_nothing_else():
    n = 3
    psis = seeded_states(6, n)
    async with swarm_session("coord-garbage") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        cfg = mission_config(n, iterations=10)
        coordinator, task = await run_mission(session, robots, cfg)
        await coordinator.wait_round(1, timeout=10)
        swarm = session.swarm
        garbage = [b"", b"\x00", b"garbage", msgpack.packb({"kind": 70}), bytes(range(256))]
        for payload in garbage:
            session.put_raw(keys.robot_key(swarm, "quantum", 1), payload)
            session.put_raw(keys.robot_key(swarm, "quantum", 77), payload)
        stranger = session.open_bus(77, role=None)  # valid reports, but not a member
        await stranger.publish(StateReport(2, Encoding.PLANE_S, psis[0], 0.0, 0.0, 0.0))
        # a member with the wrong encoding (dimension 4, not 8): refused, counted
        plane = psis[0][:4] / np.linalg.norm(psis[0][:4])
        await robots[2].bus.publish(StateReport(2, Encoding.PLANE, plane, 0.0, 0.0, 0.0))
        # an old round from a member: stale
        await robots[2].bus.publish(StateReport(0, Encoding.PLANE_S, psis[2], 0.0, 0.0, 0.0))
        result = await asyncio.wait_for(task, 30)
        rejected = coordinator.bus.stats.rejected["malformed"]
    assert rejected == 2 * len(garbage)
    assert result.counters == {"non_member": 1, "wrong_encoding": 1, "stale": 1}
    assert all(r.reports == n for r in result.rounds)
    offline = simulate(psis, target_state("plane+s", TARGET, ARENA), "cptp", None, 10)
    np.testing.assert_allclose([r.trace_distance for r in result.rounds],
                               [r.trace_distance for r in offline], atol=2e-5)


async def test_the_state_queryable_answers_with_the_latest_round():
    n = 3
    psis = seeded_states(7, n)
    async with swarm_session("coord-query") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        observer = session.open_bus(500, role=None)
        cfg = mission_config(n, iterations=4, mission_id=42)
        _, task = await run_mission(session, robots, cfg)
        result = await asyncio.wait_for(task, 30)
        replies = await observer.query(keys.state_key(session.swarm), timeout=5.0)
    assert len(replies) == 1
    state = msgpack.unpackb(replies[0])
    assert state["round"] == 4 and state["mission_id"] == 42 and state["done"] is True
    assert state["members"] == [1, 2, 3]
    assert state["trace_distance"] == pytest.approx(result.final_distance)
    rows = np.asarray(state["rho_swarm"])
    np.testing.assert_allclose(rows[..., 0] + 1j * rows[..., 1], result.final_rho, atol=1e-12)


async def test_tasks_and_roles_are_announced_and_claims_counted():
    n = 2
    psis = seeded_states(8, n)
    async with swarm_session("coord-tasks") as session:
        robots = [ScriptedRobot(session, i + 1, psis[i]) for i in range(n)]
        observer = session.open_bus(500, role=None)
        tasks = collect(observer, keys.family_pattern(session.swarm, "task"),
                        (TaskAnnounce,), keep=_message)
        roles = collect(observer, keys.family_pattern(session.swarm, "roles"),
                        (RoleAssignment,), keep=_message)
        cfg = mission_config(n, iterations=10_000, tasks=((1.0, 2.0), (5.0, 5.0)), leader=2)
        coordinator, task = await run_mission(session, robots, cfg)
        await tasks.wait_until(lambda items: len(items) == 2, timeout=10.0)
        await roles.wait_until(lambda items: len(items) == 1, timeout=10.0)
        await robots[0].bus.publish(TaskClaim(2, 3.5))
        await robots[1].bus.publish(TaskClaim(2, 1.25))
        tally = coordinator.tasks.tasks[2]
        k = 0
        while tally.claims < 2:  # rounds are the coordinator's heartbeat: wait on them
            await coordinator.wait_round(k, timeout=10)
            k += 1
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
    assert [(t.task_id, t.x, t.y) for t in tasks.items] == [(1, 1.0, 2.0), (2, 5.0, 5.0)]
    assert (roles.items[0].robot_id, roles.items[0].role) == (2, Role.LEADER)
    assert (tally.claims, tally.best_robot, tally.best_cost) == (2, 2, 1.25)
    assert coordinator.tasks.tasks[1].claims == 0
