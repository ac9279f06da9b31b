"""Robot agents over real Zenoh on loopback, driven by a scripted coordinator.

The coordinator here is a test double: a plain bus with role="coordinator" that publishes
mission control and MixingUpdates by hand and reads the StateReports. Every expected value
is computed in this file from the formulas of docs/architecture.md and algorithm.md.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time
from contextlib import asynccontextmanager

import msgpack
import numpy as np
import pytest

from protocol import (
    Encoding,
    ErrorAlert,
    Family,
    GlobalAlert,
    LowBattery,
    MissionComplete,
    MissionPause,
    MissionResume,
    MissionStart,
    MixingUpdate,
    MoveIntent,
    PositionUpdate,
    RobotMode,
    Role,
    RoleAssignment,
    StateReport,
    StatusUpdate,
    TargetCloud,
    TaskAnnounce,
    TaskClaim,
    TaskComplete,
    TaskState,
    TaskStatus,
    encode,
    keys,
)
from qswarm_net.links import LossConfig, profile
from qswarm_net.transport import SessionConfig, open_session
from robot_agent import AgentConfig, RobotAgent

from testkit import collect, free_port

pytestmark = [pytest.mark.asyncio, pytest.mark.timeout(30)]

WIRE = 2e-6  # amplitudes travel as float32
QUIET = dict(status_period_s=0.0, position_period_s=0.0, sensor_sigma=0.0)


def _endpoint(swarm: str) -> str:
    return f"tcp/127.0.0.1:{free_port()}"


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.complex128)
    return v / np.linalg.norm(v)


def _mix(psi, target, gamma) -> np.ndarray:
    """psi <- normalize(psi + gamma (psi_T - psi)), as the round protocol states it."""
    out = psi + gamma * (target - psi)
    return out / np.linalg.norm(out)


def _qubit(p: float) -> np.ndarray:
    return np.array([math.sqrt(1 - p), math.sqrt(p)])


class Coordinator:
    """The scripted coordinator: publishes what a test tells it to, collects StateReports."""

    def __init__(self, bus) -> None:
        self.bus = bus
        quantum = keys.family_pattern(bus.swarm, Family.QUANTUM)
        self.reports = collect(bus, quantum, (StateReport,))

    async def report(self, robot: int, round_: int, timeout: float = 5.0) -> StateReport:
        envs = await self.reports.wait_for(
            lambda e: e.sender == robot and e.message.round == round_, timeout=timeout
        )
        return envs[0].message

    async def start(self, mission: int = 1, target=(8.0, 8.0)) -> None:
        await self.bus.publish(MissionStart(mission, float(target[0]), float(target[1])))

    async def update(self, round_: int, target, gammas: dict[int, float], *, to=None) -> None:
        ids = np.array(list(gammas), dtype=np.uint32)
        await self.bus.publish(
            MixingUpdate(round_, _unit(target), ids, np.array(list(gammas.values()))), to=to
        )


@asynccontextmanager
async def swarm(name: str, *configs: AgentConfig, link=None):
    """A listening session with the coordinator double and one running agent per config,
    every node on `link` (None: ideal)."""
    async with open_session(SessionConfig(swarm=name, listen=(_endpoint(name),))) as session:
        coordinator = Coordinator(session.open_bus(0, role="coordinator", link=link))
        agents = [RobotAgent(session.open_bus(c.robot_id, link=link), c) for c in configs]
        runs = [asyncio.create_task(a.run()) for a in agents]
        try:
            async with asyncio.timeout(5):
                for agent in agents:
                    await agent.started.wait()
            yield coordinator, agents, runs
        finally:
            for agent in agents:
                await agent.aclose()
            await asyncio.gather(*runs, return_exceptions=True)
    for run in runs:
        assert run.exception() is None


T8 = np.eye(8)[7]  # |111>: the target corner with s = 1
PSI0 = _unit([1, 2, 1, 3, 2, 1, 4, 2])  # an explicit real initial state (positive overlap with T8)


async def test_first_report_is_round_zero_with_the_product_state_of_the_start():
    cfg = AgentConfig(robot_id=3, start=(2.0, 7.5), sensing_range=4.0, **QUIET)
    async with swarm("ag-start", cfg) as (coord, (agent,), _):
        assert agent.mode is RobotMode.IDLE
        await coord.start(target=(8.0, 2.0))
        report = await coord.report(3, 0)
    d2 = 6.0**2 + 5.5**2
    s = math.exp(-d2 / (2 * 4.0**2))
    expected = np.kron(np.kron(_qubit(0.2), _qubit(0.75)), _qubit(s))
    assert report.encoding is Encoding.PLANE_S
    assert (report.x, report.y) == (2.0, 7.5)
    assert report.proximity == pytest.approx(s)
    assert np.allclose(report.amplitudes, expected, atol=WIRE)
    assert agent.mode is RobotMode.ACTIVE and agent.report_round == 0


async def test_updates_apply_gamma_and_each_update_k_gets_report_k_plus_1():
    cfg = AgentConfig(robot_id=4, start=(5.0, 5.0), initial_state=PSI0, **QUIET)
    async with swarm("ag-mix", cfg) as (coord, (agent,), _):
        await coord.start()
        first = await coord.report(4, 0)
        assert np.allclose(first.amplitudes, PSI0, atol=WIRE)
        await coord.update(0, T8, {4: 0.3}, to=4)  # per-robot mode
        r1 = await coord.report(4, 1)
        psi1 = _mix(PSI0, T8, 0.3)
        assert np.allclose(r1.amplitudes, psi1, atol=WIRE)
        await coord.update(1, T8, {9: 0.9, 4: 0.5, 11: 0.1})  # broadcast with other robots
        r2 = await coord.report(4, 2)
        psi2 = _mix(psi1, T8, 0.5)
        assert np.allclose(r2.amplitudes, psi2, atol=WIRE)
        assert np.allclose(agent.psi, psi2, atol=1e-12)
        assert agent.last_round == 1 and agent.report_round == 2
        assert agent.counters["applied"] == 2


async def test_stale_duplicate_wrong_dimension_and_unaddressed_updates_are_ignored():
    cfg = AgentConfig(robot_id=5, start=(5.0, 5.0), initial_state=PSI0, **QUIET)
    async with swarm("ag-stale", cfg) as (coord, (agent,), _):
        await coord.start()
        await coord.report(5, 0)
        await coord.update(0, T8, {5: 0.2})
        await coord.update(1, T8, {5: 0.4})
        await coord.report(5, 2)
        psi = agent.psi
        position = agent.position
        await coord.update(0, T8, {5: 0.9})  # older round
        await coord.update(1, T8, {5: 0.9})  # the same round again
        await coord.update(2, np.eye(4)[3], {5: 0.9})  # a 2-qubit target for a 3-qubit robot
        await coord.update(2, T8, {6: 0.9})  # not addressed to it
        await agent.wait_until(
            lambda a: a.counters["stale_update"] == 1
            and a.counters["duplicate_update"] == 1
            and a.counters["wrong_dimension"] == 1
            and a.counters["not_addressed"] == 1,
            timeout=5,
        )
        assert np.array_equal(agent.psi, psi) and agent.position == position
        assert agent.last_round == 1
        await coord.update(2, T8, {5: 0.5})
        r3 = await coord.report(5, 3)
        assert np.allclose(r3.amplitudes, _mix(psi, T8, 0.5), atol=WIRE)
        assert not coord.reports.matching(lambda e: e.message.round > 3)


async def test_pause_ignores_updates_and_resume_carries_on():
    cfg = AgentConfig(robot_id=6, start=(1.0, 1.0), initial_state=PSI0, strategy="cptp", **QUIET)
    async with swarm("ag-pause", cfg) as (coord, (agent,), _):
        status = collect(coord.bus, keys.robot_key("ag-pause", Family.STATUS, 6), (StatusUpdate,))
        await coord.start(mission=7)
        await coord.report(6, 0)
        await coord.bus.publish(MissionPause(7))
        await agent.wait_until(lambda a: a.mode is RobotMode.PAUSED, timeout=5)
        await coord.update(0, T8, {6: 0.5})
        await agent.wait_until(lambda a: a.counters["paused_update"] == 1, timeout=5)
        assert agent.last_round == -1 and agent.position == (1.0, 1.0)
        assert np.array_equal(agent.psi, PSI0)
        await status.wait_for(lambda e: e.message.mode is RobotMode.PAUSED)
        await coord.bus.publish(MissionResume(7))
        await agent.wait_until(lambda a: a.mode is RobotMode.ACTIVE, timeout=5)
        await coord.update(0, T8, {6: 0.5})
        r1 = await coord.report(6, 1)
        assert np.allclose(r1.amplitudes, _mix(PSI0, T8, 0.5), atol=WIRE)
        assert (r1.x, r1.y) != (1.0, 1.0)  # it moves again


async def test_mission_complete_ends_run_with_a_done_status():
    cfg = AgentConfig(robot_id=7, start=(1.0, 1.0), **QUIET)
    async with swarm("ag-done", cfg) as (coord, (agent,), (run,)):
        status = collect(coord.bus, keys.robot_key("ag-done", Family.STATUS, 7), (StatusUpdate,))
        await coord.start(mission=3)
        await coord.report(7, 0)
        await coord.bus.publish(MissionComplete(4, True))  # another mission: not ours
        await coord.bus.publish(MissionComplete(3, True))
        async with asyncio.timeout(5):
            await run
        assert agent.mode is RobotMode.DONE
        assert agent.counters["foreign_mission"] == 1
        (done,) = await status.wait_for(lambda e: e.message.mode is RobotMode.DONE)
        assert done.message.battery == pytest.approx(agent.battery.level)


async def test_end_mission_ends_a_robot_of_that_mission_or_of_none_as_a_host_asks():
    """What a host does for a robot that lost MissionComplete: the robot of that mission,
    and an idle one, end with a DONE status; for another mission, or once done, nothing."""
    cfg = AgentConfig(robot_id=1, start=(1.0, 1.0), **QUIET)
    async with swarm("ag-end", cfg) as (coord, (agent,), (run,)):
        status = collect(coord.bus, keys.robot_key("ag-end", Family.STATUS, 1),
                           (StatusUpdate,))
        await coord.start(mission=3)
        await coord.report(1, 0)
        assert not agent.end_mission(4)  # not its mission
        assert agent.mode is RobotMode.ACTIVE
        assert agent.end_mission(3)
        assert not agent.end_mission(3)  # already done
        async with asyncio.timeout(5):
            await run
        assert agent.mode is RobotMode.DONE and agent.counters["completed_by_host"] == 1
        await status.wait_for(lambda e: e.message.mode is RobotMode.DONE)
    async with swarm("ag-end-idle", cfg) as (coord, (idle,), (run,)):
        assert idle.mode is RobotMode.IDLE  # it heard nothing of any mission
        assert idle.end_mission(3)
        async with asyncio.timeout(5):
            await run
        assert idle.mode is RobotMode.DONE and idle.counters["completed_by_host"] == 1


async def test_the_nearest_robot_wins_the_task_and_completes_it():
    near = AgentConfig(robot_id=1, start=(2.0, 2.0), strategy="cptp", beta=0.0, **QUIET)
    far = AgentConfig(robot_id=2, start=(7.0, 7.0), strategy="cptp", beta=0.0, **QUIET)
    async with swarm("ag-task", near, far) as (coord, (a, b), _):
        tasks = collect(coord.bus, keys.family_pattern("ag-task", Family.TASK))
        await coord.start()
        await coord.report(1, 0)
        await coord.report(2, 0)
        await coord.bus.publish(TaskAnnounce(9, 3.0, 3.0, 1, 0.0))
        await a.wait_until(lambda r: r.tasks.current == 9, timeout=5)
        await b.wait_until(lambda r: r.tasks.current is None and 9 in r.tasks.known, timeout=5)
        for k in range(4):  # task_rate 0.25: four rounds of work
            await coord.update(k, T8, {1: 0.1, 2: 0.1})
            await coord.report(1, k + 1)
            await coord.report(2, k + 1)
        (complete,) = await tasks.wait_for(lambda e: type(e.message) is TaskComplete)
    claims = tasks.matching(lambda e: type(e.message) is TaskClaim)
    (mine,) = [e.message for e in claims if e.sender == 1]
    assert mine.task_id == 9 and mine.cost == pytest.approx(math.sqrt(2.0))
    for env in claims:
        if env.sender == 2:
            assert env.message.cost == pytest.approx(math.sqrt(32.0))
    assert b.counters["task_claimed"] == b.counters["task_yielded"]
    assert complete.sender == 1 and complete.message == TaskComplete(9, True)
    progress = [e.message for e in tasks.matching(lambda e: type(e.message) is TaskStatus)]
    assert progress == [
        TaskStatus(9, TaskState.IN_PROGRESS, 0.25),
        TaskStatus(9, TaskState.IN_PROGRESS, 0.5),
        TaskStatus(9, TaskState.IN_PROGRESS, 0.75),
        TaskStatus(9, TaskState.DONE, 1.0),
    ]


async def test_low_battery_is_sent_once_when_the_charge_crosses_the_threshold():
    cfg = AgentConfig(
        robot_id=8, start=(1.0, 1.0), strategy="cptp", beta=1.0, max_speed=0.5, step_s=1.0,
        battery_initial=0.21, drain_per_m=0.05, drain_per_s=0.0, battery_low=0.2,
        battery_critical=0.01, **QUIET,
    )
    async with swarm("ag-battery", cfg) as (coord, (agent,), _):
        status = collect(coord.bus, keys.robot_key("ag-battery", Family.STATUS, 8), (LowBattery,))
        await coord.start(target=(9.0, 9.0))
        await coord.report(8, 0)
        for k in range(3):
            await coord.update(k, T8, {8: 0.1})
            await coord.report(8, k + 1)
        await status.wait_for(lambda e: True)
    # one full step of 0.5 m costs 0.025: 0.21 -> 0.185, below 0.2 after the first round
    (low,) = status.items
    assert low.message.battery == pytest.approx(0.185)
    assert low.message.time_left_s == pytest.approx(0.185 / (0.05 * 0.5))
    assert agent.counters["low_battery"] == 1
    assert agent.battery.level == pytest.approx(0.21 - 3 * 0.025)


async def test_sensor_faults_raise_one_error_alert_and_keep_the_last_reading():
    cfg = AgentConfig(robot_id=9, start=(1.0, 1.0), fault_probability=1.0, **QUIET)
    async with swarm("ag-fault", cfg) as (coord, (agent,), _):
        alerts = collect(coord.bus, keys.robot_key("ag-fault", Family.STATUS, 9), (ErrorAlert,))
        await coord.start()
        r0 = await coord.report(9, 0)
        await coord.update(0, T8, {9: 0.1})
        await coord.update(1, T8, {9: 0.1})
        await coord.report(9, 2)
        await alerts.wait_for(lambda e: True)
        await coord.update(2, T8, {9: 0.1})
        await coord.report(9, 3)
    assert len(alerts.items) == 1 and alerts.items[0].message.severity == 1
    assert agent.counters["sensor_fault"] == 4 and agent.error_code != 0
    assert r0.proximity == 0.0  # faulty from the start: nothing was ever read


async def test_garbage_on_its_keys_only_counts_as_rejected_and_it_keeps_working():
    name = "ag-garbage"
    cfg = AgentConfig(robot_id=10, start=(5.0, 5.0), initial_state=PSI0, neighbours=(11,), **QUIET)
    async with swarm(name, cfg) as (coord, (agent,), _):
        session = coord.bus.session
        bad_body = msgpack.packb([1, 71, 0, 1, time.time_ns(), [0, b"xx", b"", b""]])
        valid = encode(MissionStart(1, 8.0, 8.0), 0, 0, time.time_ns())
        payloads = [b"", b"\x00", b"garbage!", bad_body, valid[:-3], b"\xc1" * 40]
        targets = [
            keys.update_key(name, 10), keys.update_key(name, None), keys.global_key(name),
            keys.robot_key(name, Family.TASK, 0), keys.robot_key(name, Family.ROLES, 0),
            keys.robot_key(name, Family.LOCALIZATION, 11), keys.robot_key(name, Family.MOTION, 11),
        ]
        for key in targets:
            for payload in payloads:
                session.put_raw(key, payload)
        await coord.start()
        await coord.report(10, 0)
        await coord.update(0, T8, {10: 0.5})
        r1 = await coord.report(10, 1)
        assert np.allclose(r1.amplitudes, _mix(PSI0, T8, 0.5), atol=WIRE)
        assert agent.bus.stats.rejected["malformed"] == len(targets) * len(payloads)
        assert agent.bus.stats.rejected["handler_error"] == 0
        assert agent.counters["internal_error"] == 0
        assert set(agent.counters) <= {"mission_start", "applied", "reports", "moves"}


async def test_a_restarted_coordinator_is_followed_from_its_start_and_a_far_one_on_proof():
    cfg = AgentConfig(robot_id=6, start=(5.0, 5.0), initial_state=PSI0, round_window=10,
                      round_confirmations=3, **QUIET)
    async with swarm("ag-follow", cfg) as (coord, (agent,), _):
        await coord.start()
        await coord.report(6, 0)
        for k in range(5):
            await coord.update(k, T8, {6: 0.1})
        await coord.report(6, 5)
        # the coordinator starts again (same mission) and counts its rounds from 0
        await coord.start()
        await coord.update(0, T8, {6: 0.1})
        await agent.wait_until(lambda a: a.last_round == 0, timeout=5)
        assert agent.counters["duplicate_start"] == 1 and agent.counters["applied"] == 6
        # it is now far ahead (the robot was cut off): believed after 3 consistent rounds
        for k in (500, 501, 502):
            await coord.update(k, T8, {6: 0.1})
        await agent.wait_until(lambda a: a.last_round == 502, timeout=5)
        assert agent.counters["round_out_of_window"] == 2 and agent.counters["round_jump"] == 1
        await coord.report(6, 503)
        # and a lone far round after that is not
        await coord.update(90_000, T8, {6: 0.1})
        await coord.update(503, T8, {6: 0.1})
        await agent.wait_until(lambda a: a.last_round == 503, timeout=5)
        assert agent.counters["round_out_of_window"] == 3


async def test_a_robot_that_missed_mission_start_joins_on_its_first_update():
    cfg = AgentConfig(robot_id=12, start=(5.0, 5.0), initial_state=PSI0, **QUIET)
    async with swarm("ag-late", cfg) as (coord, (agent,), _):
        await coord.update(6, T8, {12: 0.25})
        r7 = await coord.report(12, 7)
        assert np.allclose(r7.amplitudes, _mix(PSI0, T8, 0.25), atol=WIRE)
        assert agent.mode is RobotMode.ACTIVE and agent.counters["late_join"] == 1
        await coord.start(mission=2)  # a repeated MissionStart of the running mission
        await agent.wait_until(lambda a: a.mission_id == 2, timeout=5)
        assert agent.last_round == 6 and agent.counters["mission_adopted"] == 1


async def test_hybrid_moves_by_consensus_over_the_neighbours_it_hears_only():
    name = "ag-consensus"
    me = AgentConfig(robot_id=1, start=(2.0, 2.0), neighbours=(2,), strategy="hybrid", beta=0.5,
                     attraction=0.25, max_speed=100.0, min_separation=0.0, **QUIET)
    heard = AgentConfig(robot_id=2, start=(4.0, 6.0), sensor_sigma=0.0, status_period_s=0.0,
                        position_period_s=0.02)
    unheard = AgentConfig(robot_id=3, start=(9.0, 1.0), sensor_sigma=0.0, status_period_s=0.0,
                          position_period_s=0.02)
    async with swarm(name, me, heard, unheard) as (coord, (a, _, _), _):
        localization = keys.family_pattern(name, Family.LOCALIZATION)
        positions = collect(coord.bus, localization, (PositionUpdate,))
        await positions.wait_for(lambda e: e.sender == 3, count=3)
        await a.wait_until(lambda r: r.heard() == {2}, timeout=5)
        assert 3 not in a.state.heard
        await coord.bus.publish(MissionStart(1, 8.0, 8.0))
        await coord.report(1, 0)
        await coord.bus.publish(TargetCloud(0, 6.0, 2.0, 1.0))
        await a.wait_until(lambda r: r.cloud is not None, timeout=5)
        await coord.update(0, T8, {1: 0.1})
        r1 = await coord.report(1, 1)
    # x += 0.5 (x_2 - x) + 0.25 (c - x) = (2, 2) + (1, 2) + (1, 0)
    assert (r1.x, r1.y) == pytest.approx((4.0, 4.0))


async def test_scout_role_doubles_the_step_and_an_alert_sends_it_home():
    name = "ag-role"
    cfg = AgentConfig(robot_id=13, start=(1.0, 1.0), strategy="cptp", beta=1.0, max_speed=0.5,
                      step_s=1.0, alert_level=2, min_separation=0.0, **QUIET)
    async with swarm(name, cfg) as (coord, (agent,), _):
        intents = collect(coord.bus, keys.robot_key(name, Family.MOTION, 13), (MoveIntent,))
        await coord.start(target=(9.0, 1.0))
        await coord.report(13, 0)
        await coord.update(0, T8, {13: 0.1})
        r1 = await coord.report(13, 1)
        assert (r1.x, r1.y) == pytest.approx((1.5, 1.0))
        await coord.bus.publish(RoleAssignment(14, Role.LEADER))  # someone else's
        await coord.bus.publish(RoleAssignment(13, Role.SCOUT))
        await agent.wait_until(lambda a: a.role is Role.SCOUT, timeout=5)
        await coord.update(1, T8, {13: 0.1})
        r2 = await coord.report(13, 2)
        assert (r2.x, r2.y) == pytest.approx((2.5, 1.0))
        await coord.bus.publish(GlobalAlert(1, 5, "info only"))
        await coord.bus.publish(GlobalAlert(3, 6, "storm"))
        await agent.wait_until(lambda a: a.mode is RobotMode.RETURNING, timeout=5)
        assert agent.counters["alert_level_1"] == 1
        await coord.update(2, T8, {13: 0.1})
        r3 = await coord.report(13, 3)
        assert (r3.x, r3.y) == pytest.approx((1.5, 1.0))  # one scout step back toward home
        await intents.wait_for(lambda e: True, count=3)
    (i1, _, i3) = (e.message for e in intents.items)
    assert (i1.x, i1.vx, i1.horizon_s) == pytest.approx((1.5, 0.5, 1.0))
    assert (i3.x, i3.vx) == pytest.approx((1.5, -1.0))


async def test_agent_on_its_own_client_session_is_announced_ready_and_follows_the_rounds():
    name = "ag-remote"
    endpoint = _endpoint(name)
    listen = SessionConfig(swarm=name, listen=(endpoint,))
    client = SessionConfig(swarm=name, mode="client", connect=(endpoint,))
    cfg = AgentConfig(robot_id=20, start=(3.0, 3.0), initial_state=PSI0, **QUIET)
    async with open_session(listen) as home, open_session(client) as remote:
        coord = Coordinator(home.open_bus(0, role="coordinator"))
        bus = remote.open_bus(20, announce=False)
        agent = RobotAgent(bus, cfg)
        assert not bus.announced
        run = asyncio.create_task(agent.run())
        # run() announces the robot only after subscribing, and Zenoh delivers the
        # declarations in order: once the robot is a member, one MissionStart reaches it
        await coord.bus.wait_members(1, timeout=5)
        assert bus.announced
        await coord.start()
        await coord.report(20, 0)
        await coord.update(0, T8, {20: 0.5})
        r1 = await coord.report(20, 1)
        assert np.allclose(r1.amplitudes, _mix(PSI0, T8, 0.5), atol=WIRE)
        await coord.bus.publish(MissionComplete(1, True))
        async with asyncio.timeout(5):
            await run
        assert agent.mode is RobotMode.DONE
        assert len(coord.reports.matching(lambda e: e.message.round == 0)) == 1


async def test_rounds_over_a_shaped_radio_link_with_timers_running():
    # 802.15.4 without loss: airtime and CSMA on a shared medium apply to every frame;
    # time_scale 20 keeps it quick.
    link = dataclasses.replace(profile("zigbee"), loss=LossConfig(), time_scale=20.0)
    name = "ag-zigbee"
    configs = [
        AgentConfig(robot_id=i, start=(float(i), 2.0), initial_state=PSI0, neighbours=(1, 2),
                    status_period_s=1.0, position_period_s=0.5, sensor_sigma=0.0)
        for i in (1, 2)
    ]
    async with swarm(name, *configs, link=link) as (coord, agents, _):
        status = collect(coord.bus, keys.family_pattern(name, Family.STATUS), (StatusUpdate,))
        await coord.start()
        for k in range(3):
            if k:
                await coord.update(k - 1, T8, {1: 0.5, 2: 0.5})
            r1, r2 = await coord.report(1, k), await coord.report(2, k)
        expected = _mix(_mix(PSI0, T8, 0.5), T8, 0.5)
        assert np.allclose(r1.amplitudes, expected, atol=WIRE)
        assert np.allclose(r2.amplitudes, expected, atol=WIRE)
        await status.wait_for(lambda e: e.sender == 1)
        await status.wait_for(lambda e: e.sender == 2)
        await agents[0].wait_until(lambda a: a.heard() == {2}, timeout=5)
        stats = agents[0].bus.link_stats
        assert stats.frames_sent >= 4 and stats.airtime_s > 0  # 3 reports, a status, ...
        assert all(a.counters["link_dropped"] == 0 for a in agents)
