"""Replay: a recording put back on Zenoh reaches a fresh subscriber, in order."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import pytest_asyncio

from protocol import (
    Encoding,
    PositionUpdate,
    RobotMode,
    RoundSummary,
    StateReport,
    StatusUpdate,
    keys,
)
from qswarm_net.errors import ConfigError
from qswarm_net.recording import iter_frames, replay, start_recorder
from qswarm_net.transport import SessionConfig, open_session

from testkit import Collector, free_port, wait_matching

pytestmark = pytest.mark.asyncio


async def make_recording(path, swarm: str) -> list[tuple[str, bytes]]:
    """Record real traffic of a few kinds, spaced in time; returns (topic, data) in file order."""
    rng = np.random.default_rng(9)
    cfg = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    async with open_session(cfg) as session:
        recorder = await start_recorder(session, path)
        robots = [session.open_bus(i) for i in (1, 2, 3)]
        coordinator = session.open_bus(0, role="coordinator")
        count = 0
        for k in range(8):
            for bus in robots:
                psi = np.abs(rng.normal(size=4))
                psi /= np.linalg.norm(psi)
                await bus.publish(StateReport(k, Encoding.PLANE, psi, 0.0, 0.0, 0.2))
                await bus.publish(StatusUpdate(0.9, RobotMode.ACTIVE, 0))
                await bus.publish(PositionUpdate(float(k), 1.0, 0.0))
                count += 3
            await coordinator.publish(RoundSummary(k, 0.5 / (k + 1), 3, 0))
            count += 1
            await asyncio.sleep(0.003)  # recorded gaps that the replay must reproduce
        await recorder.wait_received(count, timeout=10)
        await recorder.aclose()
    return [(f.topic, f.data) for f in iter_frames(path)]


@pytest_asyncio.fixture
async def endpoints():
    """A replaying session and a fresh subscriber session connected to it."""
    swarm = "replay"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    source = SessionConfig(swarm=swarm, listen=(endpoint,))
    sink = SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))
    async with open_session(source) as player, open_session(sink) as listener:
        inbox = Collector(keep=lambda key, payload, attachment: (key, payload))
        listener.add_receiver(keys.swarm_pattern(swarm), inbox)
        await wait_matching(player, keys.robot_key(swarm, "status", 1))
        yield player, inbox


async def test_replay_reproduces_messages_and_order(tmp_path, endpoints):
    player, inbox = endpoints
    recorded = await make_recording(tmp_path / "run.mcap", "replay")
    first, last = (f.log_time for f in (next(iter_frames(tmp_path / "run.mcap")),
                                         list(iter_frames(tmp_path / "run.mcap"))[-1]))
    rate = 2.0
    stats = await replay(player, tmp_path / "run.mcap", rate=rate)
    assert stats.published == len(recorded) and stats.passes == 1
    assert stats.duration_s >= (last - first) / 1e9 / rate  # it keeps the recorded spacing
    assert await inbox.wait(len(recorded), timeout=10.0) == recorded


async def test_replay_filters_keys_and_loops(tmp_path, endpoints):
    player, inbox = endpoints
    path = tmp_path / "run.mcap"
    recorded = await make_recording(path, "replay")
    quantum = [r for r in recorded if "/quantum/" in r[0]]
    published = 0
    done = asyncio.Event()

    def count(frame) -> None:
        nonlocal published
        published += 1
        if published == 2 * len(quantum):
            done.set()

    task = asyncio.ensure_future(replay(player, path, rate=20.0, loop=True,
                                        keys=keys.family_pattern("replay", "quantum"),
                                        on_publish=count))
    await asyncio.wait_for(done.wait(), 10)
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    got = await inbox.wait(2 * len(quantum), timeout=10.0)
    assert got[: 2 * len(quantum)] == quantum + quantum


@pytest.mark.parametrize("rate", [0, -1.0, float("inf"), float("nan")])
async def test_a_bad_rate_names_the_field(tmp_path, endpoints, rate):
    player, _ = endpoints
    with pytest.raises(ConfigError) as info:
        await replay(player, tmp_path / "absent.mcap", rate=rate)
    assert info.value.field == "rate"
