"""Attacks on a running swarm without security: replayed, out-of-range and unadmitted input.

Each test runs a swarm (10 robots, seed 1) on a steady link (a constant 15 ms latency, a
Wi-Fi MTU, nothing lost, so the same seed gives the same run) for a fixed number of rounds,
attacks it from a plain zenoh-python client connected to its endpoint with frames built by
`protocol.encode` or by hand (docs/protocol.md), and checks that the attack had no effect:
the final distance equals the clean run's, and the refusal is counted by reason. Only
well-formed forgeries with fresh fields are beyond this (they need authentication).
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import struct
import time
from collections.abc import Callable
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh

from protocol import (
    MissionComplete,
    MixingUpdate,
    TargetCloud,
    TaskClaim,
    encode,
    keys,
)
from qswarm_net.errors import ConfigError
from qswarm_net.swarm import Mission, open_swarm
from qswarm_net.testing import SwarmHandle
from qswarm_net.transport import SessionConfig

pytestmark = pytest.mark.asyncio

ROUNDS = 24
ATTACK_ROUND = 4
ROBOTS = 10
SEED = 1
_clean: dict[tuple[str, int, bool], float] = {}
_BLOCK = zenoh.CongestionControl.BLOCK  # an attacker's frames are not dropped on the way


@pytest.fixture(scope="module")
def steady(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("links") / "steady.toml"
    path.write_text('max_payload_bytes = 1472\n[latency]\nkind = "constant"\nvalue_s = 0.015\n')
    return str(path)


def _handle(link: str, rounds: int = ROUNDS, **options) -> SwarmHandle:
    return SwarmHandle(ROBOTS, link=link, seed=SEED, strategy="hybrid", iterations=rounds,
                       **options)


async def _finish(swarm: SwarmHandle) -> float:
    await swarm.coordinator.done.wait()
    result = swarm.coordinator.result
    assert result is not None and len(result.rounds) == swarm.mission.iterations + 1
    return float(result.final_distance)


async def _clean_distance(link: str, rounds: int = ROUNDS, *, patient: bool = True) -> float:
    if (link, rounds, patient) not in _clean:
        async with _handle(link, rounds) as swarm:
            if patient:
                _be_patient(swarm)
            _clean[link, rounds, patient] = await _finish(swarm)
    return _clean[link, rounds, patient]


def _be_patient(swarm: SwarmHandle) -> None:
    """Let every round wait seconds for its reports: the coordinator still goes on as soon
    as all are in, but a host busy with a flood (or other work) never makes one miss its
    round, which would change D for a reason that is not the attack's."""
    coordinator = swarm.coordinator
    coordinator.config = dataclasses.replace(coordinator.config, slack_s=5.0)


def _attacker(swarm: SwarmHandle) -> zenoh.Session:
    """A plain Zenoh client of the swarm's endpoint: no qswarm code in between."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([swarm.endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _target(swarm: SwarmHandle) -> np.ndarray:
    return swarm.coordinator.target_psi


Puts = list[tuple[str, bytes, bytes | None]]


async def _attack(swarm: SwarmHandle, make_puts: Callable[[int], Puts],
                  refused: Callable[[], bool], what: str) -> None:
    """At round ATTACK_ROUND, put the frames `make_puts(now_ns)` builds, then wait until
    `refused()` says they were judged, while the mission still runs (else the test could
    not fail)."""
    await swarm.coordinator.wait_round(ATTACK_ROUND, swarm.wall_timeout(30))
    puts = make_puts(time.time_ns())
    with _attacker(swarm) as z:
        for key, payload, attachment in puts:
            z.put(key, payload, attachment=attachment, congestion_control=_BLOCK)
        await swarm.wait_until(refused, what=what, timeout=10)
    assert not swarm.coordinator.done.is_set(), "the attack landed after the mission ended"


def _rejected(swarm: SwarmHandle, who: str, reason: str) -> int:
    return swarm.stats()["rejected_input"][who][reason]


async def test_a_stamp_far_in_the_future_is_rejected_and_does_not_freeze_the_swarm(steady):
    clean = await _clean_distance(steady)
    async with _handle(steady) as swarm:
        _be_patient(swarm)
        # built by hand as docs/protocol.md lays out a frame: [version, kind, sender, seq,
        # stamp_ns, body]; a MixingUpdate for no robot, stamped 2**64 - 1
        target = _target(swarm)
        amps = b"\x00" + target.real.astype("<f4").tobytes()
        body = [1, amps, b"\x02", b""]
        frame = msgpack.packb([1, 71, 0, 0, 2**64 - 1, body])
        key = keys.update_key(swarm.name, None)
        await _attack(swarm, lambda now: [(key, frame, None)],
                      lambda: _rejected(swarm, "bus", "future_stamp") >= ROBOTS, "the refusal")
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)


async def test_rounds_far_from_the_coordinators_are_not_believed(steady):
    clean = await _clean_distance(steady)
    async with _handle(steady) as swarm:
        _be_patient(swarm)
        target = _target(swarm)
        ids = np.arange(1, ROBOTS + 1, dtype=np.uint32)
        key = keys.update_key(swarm.name, None)
        cloud = TargetCloud(2**32 - 1, 0.8, 1.0, 0.5)
        mixing = MixingUpdate(2**32 - 2, target, ids, np.full(ROBOTS, 0.9))
        await _attack(swarm, lambda now: [(key, encode(cloud, 0, 0, now), None),
                                          (key, encode(mixing, 0, 0, now), None)],
                      lambda: _rejected(swarm, "robots", "round_out_of_window") >= 2 * ROBOTS,
                      "the refusals")
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)
        agent = swarm.agents[1]
        assert agent.cloud is not None and agent.cloud[:2] != (0.8, 1.0)


async def test_commands_from_a_robot_key_or_an_old_run_or_another_mission_are_refused(steady):
    clean = await _clean_distance(steady)
    async with _handle(steady) as swarm:
        _be_patient(swarm)
        key = keys.global_key(swarm.name)
        mission = swarm.coordinator.config.mission_id

        def puts(now: int) -> Puts:
            return [
                # sent as robot 3 on the coordinator's key
                (key, encode(MissionComplete(mission, True), 3, 0, now), None),
                # a replay of an older run: the same mission, stamped an hour ago
                (key, encode(MissionComplete(mission, True), 0, 0, now - 3600 * 10**9), None),
                # a run of a minute ago replayed: within the age window, before our start
                (key, encode(MissionComplete(mission, True), 0, 9, now - 60 * 10**9), None),
                # another mission's end, fresh (after the replay: else that one is stale)
                (key, encode(MissionComplete(mission + 1, True), 0, 5, now), None),
            ]

        await _attack(swarm, puts,
                      lambda: (_rejected(swarm, "bus", "sender_mismatch") >= ROBOTS
                               and _rejected(swarm, "bus", "expired_stamp") >= ROBOTS
                               and _rejected(swarm, "robots", "foreign_mission") >= ROBOTS
                               and _rejected(swarm, "robots", "before_start") >= ROBOTS),
                      "the refusals")
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)


async def test_a_token_that_never_reports_is_waited_for_only_a_few_rounds(steady):
    clean = await _clean_distance(steady, patient=False)  # its waits are the point
    async with _handle(steady) as swarm:
        await swarm.coordinator.wait_round(ATTACK_ROUND, swarm.wall_timeout(30))
        with _attacker(swarm) as z:
            token = z.liveliness().declare_token(keys.alive_robot_key(swarm.name, 500))
            await swarm.wait_until(lambda: 500 in swarm.coordinator.members(), what="the join")
            final = await _finish(swarm)
            token.undeclare()
        rounds = swarm.coordinator.result.rounds
        waited = [r.round for r in rounds if r.missing]
        admission = swarm.coordinator.config.admission_rounds
        assert 1 <= len(waited) <= admission, waited
        assert all(r.missing == 0 for r in rounds[waited[-1] + 1:])
        assert swarm.coordinator.counters["unadmitted"] == 1
        assert swarm.stats()["membership"]["unadmitted"] == 1
        assert "unadmitted" not in swarm.stats()["rejected_input"]["coordinator"]
        assert final == pytest.approx(clean, abs=1e-12)


async def test_a_flood_of_new_senders_costs_bounded_tables(steady):
    rounds = 80  # a flood in small batches takes a while on a busy host
    clean = await _clean_distance(steady, rounds)
    cap, senders, batch = 256, 1_500, 50
    async with _handle(steady, rounds, session_options={"max_sources": cap}) as swarm:
        _be_patient(swarm)
        await swarm.coordinator.wait_round(ATTACK_ROUND, swarm.wall_timeout(30))
        buses = swarm.swarm.buses()

        def delivered() -> int:
            return sum(bus.stats.delivered["task"] for bus in buses)

        with _attacker(swarm) as z:
            # in batches, each judged by every node before the next: the flood's CPU cost
            # must not make a round miss its reports, which would change D for another reason
            for lo in range(0, senders, batch):
                now = time.time_ns()
                for i in range(lo, lo + batch):
                    z.put(keys.robot_key(swarm.name, "task", 1000 + i),
                          encode(TaskClaim(100_000 + i, 1.0), 1000 + i, 0, now),
                          congestion_control=_BLOCK)
                await swarm.wait_until(lambda n=lo + batch: delivered() >= n * len(buses),
                                       what="the flood", timeout=10)
        assert not swarm.coordinator.done.is_set(), "the attack landed after the mission ended"
        for bus in buses:
            for sub in bus._subs:
                assert len(sub._order) <= cap
                if sub._rx is not None:
                    assert len(sub._rx._peers) <= cap
        for agent in swarm.agents.values():
            assert len(agent.tasks) <= agent.tasks.max_unannounced < senders
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)


async def test_fragment_headers_claiming_huge_frames_allocate_nothing(steady, tmp_path: Path):
    from qswarm_net.recording import start_recorder

    clean = await _clean_distance(steady)
    async with _handle(steady) as swarm:
        _be_patient(swarm)
        recorder = await start_recorder(swarm.swarm.hub, tmp_path / "r.mcap")
        try:
            key = keys.robot_key(swarm.name, "quantum", 5)
            header = struct.Struct("<BIHH")  # tag, message id, index, count (docs/links.md)
            chunk = b"\x00" * 1472
            puts = [(key, chunk, header.pack(0xF1, 7000 + i, 0, 65_535)) for i in range(300)]
            coordinator = swarm.coordinator.bus.stats.rejected
            await _attack(swarm, lambda now: puts,
                          lambda: coordinator["malformed"] >= 300 and recorder.rejected >= 300,
                          "the refusals")
            for bus in swarm.swarm.buses():
                for sub in bus._subs:
                    if sub._rx is not None:
                        assert len(sub._rx._reassembler) == 0
            assert len(recorder._reassembler) == 0
        finally:
            await recorder.aclose()
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)


async def test_a_second_coordinator_on_the_same_swarm_is_refused(steady):
    clean = await _clean_distance(steady)
    async with _handle(steady) as swarm:
        _be_patient(swarm)
        await swarm.coordinator.wait_round(ATTACK_ROUND, swarm.wall_timeout(30))
        second = Mission.checked(robots=3, link=steady, seed=2, iterations=ROUNDS,
                                 swarm=swarm.name)
        session = SessionConfig(swarm=swarm.name, connect=(swarm.endpoint,), mode="client")
        with pytest.raises(ConfigError) as info:
            async with open_swarm(second, session=session):
                pass
        assert info.value.field == "swarm" and repr(swarm.name) in str(info.value)
        assert not swarm.coordinator.done.is_set()
        assert await _finish(swarm) == pytest.approx(clean, abs=1e-12)


async def test_a_forged_mission_complete_stops_the_robots_and_then_the_coordinator(steady):
    """A fresh, well-formed MissionComplete on the coordinator's key is beyond these checks
    (only security stops it): every robot stops. The coordinator then notices that nobody
    reports and ends the mission after `silent_rounds` empty rounds, instead of running its
    remaining rounds empty."""
    async with _handle(steady) as swarm:
        silent = 3
        coordinator = swarm.coordinator
        coordinator.config = dataclasses.replace(coordinator.config, silent_rounds=silent)
        key = keys.global_key(swarm.name)
        mission = coordinator.config.mission_id
        await coordinator.wait_round(ATTACK_ROUND, swarm.wall_timeout(30))
        with _attacker(swarm) as z:
            z.put(key, encode(MissionComplete(mission, True), 0, 1000, time.time_ns()),
                  congestion_control=_BLOCK)
            await asyncio.wait_for(coordinator.done.wait(), swarm.wall_timeout(30))
        rounds = coordinator.result.rounds
        assert len(rounds) < ROUNDS + 1, "the coordinator ran every round"
        assert [r.reports for r in rounds[-silent:]] == [0] * silent
        assert rounds[-silent - 1].reports > 0
        assert not coordinator.result.converged
