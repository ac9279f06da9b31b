"""Recording real Zenoh traffic: what the file holds, garbage, fragments, crashes, errors."""

from __future__ import annotations

import shutil
from collections import Counter

import msgpack
import numpy as np
import pytest

from protocol import (
    Encoding,
    MissionStart,
    MixingUpdate,
    MoveIntent,
    PositionUpdate,
    RobotMode,
    RoundSummary,
    StateReport,
    StatusUpdate,
    TargetCloud,
    TaskClaim,
    decode,
    encode,
    keys,
)
from qswarm_net.errors import RecordingError
from qswarm_net.links import pack_header, split
from qswarm_net.recording import part_path, read_recording, start_recorder, summarize
from qswarm_net.transport import SessionConfig, open_session

from testkit import free_port, read_mcap

pytestmark = pytest.mark.asyncio


def config(swarm: str) -> SessionConfig:
    return SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = np.abs(rng.normal(size=n))
    return v / np.linalg.norm(v)


def wire(msg, sender: int):
    """The message as a receiver gets it back (vectors travel as float32)."""
    return decode(encode(msg, sender, 0, 0)).message


async def publish_traffic(
    session, swarm: str, rng: np.random.Generator
) -> list[tuple[int, str, object]]:
    """A known mix of kinds from two robots and the coordinator: [(sender, key, message)]."""
    robots = {i: session.open_bus(i) for i in (1, 2)}
    coordinator = session.open_bus(0, role="coordinator")
    sent = []

    async def send(bus, msg, to=None):
        await bus.publish(msg, to=to)
        sent.append((bus.node_id, keys.key_for(msg, swarm, bus.node_id, to), msg))

    await send(coordinator, MissionStart(1, 8.0, 8.0))
    for k in range(6):
        for bus in robots.values():
            await send(bus, StatusUpdate(float(rng.uniform()), RobotMode.ACTIVE, 0))
            await send(bus, PositionUpdate(float(rng.normal()), float(rng.normal()), 0.5))
            await send(bus, StateReport(k, Encoding.PLANE_S, unit(rng, 8), 1.0, 2.0, 0.5))
            await send(bus, MoveIntent(1.0, 1.0, 0.1, 0.0, 2.0))
        await send(coordinator, RoundSummary(k, 1.0 / (k + 1), 2, 0))
        gammas = np.array([0.2, 0.4])
        await send(coordinator, MixingUpdate(k, unit(rng, 8), np.array([1, 2]), gammas))
        await send(coordinator, MixingUpdate(k, unit(rng, 8), np.array([1]), np.array([0.3])), to=1)
        await send(coordinator, TargetCloud(k, 8.0, 8.0, 0.5))
    await send(robots[2], TaskClaim(3, 1.5))
    return sent


GARBAGE = [
    bytes(range(256)) * 2,                                        # not msgpack at all
    msgpack.packb([1, 2, 3]),                                     # msgpack, not a frame
    msgpack.packb([1, 250, 1, 0, 0, []]),                         # an unknown kind
]


async def test_recording_holds_what_the_recorder_received(tmp_path):
    swarm = "recreal"
    rng = np.random.default_rng(31)
    path = tmp_path / "run.mcap"
    metadata = {"profile": "ideal", "strategy": "hybrid", "seed": "31"}
    async with open_session(config(swarm)) as session:
        recorder = await start_recorder(session, path, metadata=metadata)
        sent = await publish_traffic(session, swarm, rng)
        truncated = encode(StatusUpdate(0.5, RobotMode.IDLE, 0), 9, 0, 1)[:-3]
        for junk in [*GARBAGE, truncated]:
            session.put_raw(keys.robot_key(swarm, "status", 9), junk)
        # A frame too big for the link's MTU, in fragments with their headers as attachments.
        big_msg = MixingUpdate(9, unit(rng, 8), np.arange(1, 2001), rng.uniform(0, 1, 2000))
        big = encode(big_msg, 0, 999, 12345)
        pieces = split(big, 700)
        for index, piece in enumerate(pieces):
            session.put_raw(keys.update_key(swarm, None), piece,
                            attachment=pack_header(41, index, len(pieces)))
        garbage = len(GARBAGE) + 1
        await recorder.wait_received(len(sent) + garbage + 1, timeout=10)
        assert not path.exists() and part_path(path).exists()
        assert await recorder.aclose() == path

    assert recorder.received == len(sent) + garbage + 1
    assert recorder.rejected == garbage
    assert recorder.written == len(sent) + 1
    assert recorder.fragments == len(pieces) > 1
    assert recorder.bridge_dropped == 0
    assert not part_path(path).exists()

    records = read_mcap(path).records  # the mcap library's own reader, every CRC checked
    assert len(records) == recorder.written
    envelopes = [decode(m.data) for _, _, m in records]
    assert any(m.data == big for _, _, m in records)

    by_sender: dict[int, list] = {}
    for (_, channel, message), env in zip(records, envelopes, strict=True):
        assert message.publish_time == env.stamp_ns and message.sequence == env.seq
        if env.seq != 999:
            by_sender.setdefault(env.sender, []).append((channel.topic, env.message))
    for sender in (0, 1, 2):
        expected = [(key, wire(msg, sender)) for s, key, msg in sent if s == sender]
        assert by_sender[sender] == expected  # every message, in its order, on its key

    summary = summarize(path)
    assert summary["messages"] == recorder.written
    kinds = Counter(msg.KIND for _, _, msg in sent) + Counter({MixingUpdate.KIND: 1})
    assert {k["kind"]: k["messages"] for k in summary["kinds"]} == kinds
    channels = Counter((key, msg.KIND) for _, key, msg in sent)
    channels[(keys.update_key(swarm, None), MixingUpdate.KIND)] += 1
    assert {(c["topic"], c["kind"]): c["messages"] for c in summary["channels"]} == channels
    run = summary["metadata"]["qswarm"]
    assert {k: run[k] for k in metadata} == metadata
    assert run["swarm"] == swarm and run["keys"] == keys.swarm_pattern(swarm)
    counters = summary["metadata"]["qswarm.recorder"]
    assert counters["written"] == str(recorder.written) and counters["rejected"] == str(garbage)


async def test_a_key_expression_limits_what_is_recorded(tmp_path):
    swarm = "reckeys"
    path = tmp_path / "status.mcap"
    async with open_session(config(swarm)) as session:
        recorder = await start_recorder(session, path, keys=keys.family_pattern(swarm, "status"))
        sent = await publish_traffic(session, swarm, np.random.default_rng(2))
        status = [(s, key, m) for s, key, m in sent if "/status/" in key]
        await recorder.wait_received(len(status), timeout=10)
        await recorder.aclose()
    got = list(read_recording(path))
    assert [(m.envelope.sender, m.topic, m.envelope.message) for m in got] == [
        (s, key, wire(m, s)) for s, key, m in status]


async def test_an_exception_still_finishes_the_file(tmp_path):
    swarm = "recexc"
    path = tmp_path / "run.mcap"
    async with open_session(config(swarm)) as session:
        recorder = await start_recorder(session, path)
        bus = session.open_bus(4)
        with pytest.raises(KeyError):
            async with recorder:
                for _ in range(5):
                    await bus.publish(StatusUpdate(0.5, RobotMode.IDLE, 0))
                await recorder.wait_received(5, timeout=10)
                raise KeyError("boom")
    assert recorder.closed and summarize(path)["messages"] == 5


async def test_a_crash_loses_at_most_the_chunk_in_progress(tmp_path):
    swarm = "reccrash"
    path = tmp_path / "run.mcap"
    rng = np.random.default_rng(4)
    chunk = 1024
    async with open_session(config(swarm)) as session:
        recorder = await start_recorder(session, path, chunk_size=chunk)
        bus = session.open_bus(1)
        frames = 300
        for k in range(frames):
            await bus.publish(StateReport(k, Encoding.PLANE_S, unit(rng, 8), 0.0, 0.0, 0.5))
        await recorder.wait_received(frames, timeout=10)
        image = tmp_path / "killed.mcap.part"
        shutil.copyfile(part_path(path), image)  # the disk if the process died right now
        await recorder.aclose()
    complete = [m.data for m in read_recording(path)]
    survived = [m.data for m in read_recording(image)]
    assert len(complete) == frames
    assert survived == complete[: len(survived)]
    record_bytes = 31 + min(len(d) for d in complete)  # an MCAP Message record's size
    assert frames - len(survived) <= chunk // record_bytes + 1


async def test_an_unwritable_path_is_a_clear_error(tmp_path):
    swarm = "recbad"
    async with open_session(config(swarm)) as session:
        missing = tmp_path / "no-such-folder" / "run.mcap"
        with pytest.raises(RecordingError, match="no-such-folder"):
            await start_recorder(session, missing)
        (tmp_path / "taken.mcap").write_bytes(b"keep me")
        with pytest.raises(RecordingError, match="exists"):
            await start_recorder(session, tmp_path / "taken.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.mcap"]
    assert (tmp_path / "taken.mcap").read_bytes() == b"keep me"
