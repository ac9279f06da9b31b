"""The Zenoh transport over real sessions on loopback."""

from __future__ import annotations

import asyncio
import random
import time

import pytest

from protocol import (
    Family,
    MissionStart,
    PositionUpdate,
    RobotMode,
    StatusUpdate,
    decode,
    encode,
    keys,
)
from qswarm_net.errors import TransportError
from qswarm_net.transport import SessionConfig, open_bus, open_session

from testkit import Collector, free_port

pytestmark = pytest.mark.asyncio


def _configs(swarm: str) -> tuple[SessionConfig, SessionConfig]:
    """A listening peer and a client that connects to it, on a fresh loopback port."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    return (
        SessionConfig(swarm=swarm, listen=(endpoint,)),
        SessionConfig(swarm=swarm, mode="client", connect=(endpoint,)),
    )


async def test_message_crosses_two_sessions_and_keeps_its_fields():
    listen, connect = _configs("xsess")
    async with open_session(listen) as a, open_session(connect) as b:
        sender = a.open_bus(7)
        receiver = b.open_bus(8)
        await receiver.wait_members(2, timeout=5)
        with receiver.listen(keys.family_pattern("xsess", Family.LOCALIZATION)) as inbox:
            sent = PositionUpdate(x=1.5, y=-2.25, heading=0.5)
            # The subscription may need a moment to propagate to the other session.
            async with asyncio.timeout(5):
                while True:
                    await sender.publish(sent)
                    try:
                        env, key = await inbox.get(timeout=0.2)
                        break
                    except TimeoutError:
                        continue
        assert key == keys.robot_key("xsess", Family.LOCALIZATION, 7)
        assert env.sender == 7
        assert env.message == sent


async def test_nodes_sharing_a_session_hear_each_other():
    listen, _ = _configs("shared")
    async with open_session(listen) as session:
        a = session.open_bus(0, role="coordinator")  # the global key is the coordinator's
        b = session.open_bus(2)
        got = Collector()
        b.subscribe(keys.global_key("shared"), got)
        await a.publish(MissionStart(mission_id=3, target_x=1.0, target_y=2.0))
        got = await got.wait()
        assert got[0].message == MissionStart(mission_id=3, target_x=1.0, target_y=2.0)
        assert a.stats.sent["global"] == 1
        assert b.stats.delivered["global"] == 1


async def test_liveliness_join_and_leave_are_seen_within_a_second():
    listen, connect = _configs("alive")
    async with open_session(listen) as watcher_session:
        watcher = watcher_session.open_bus(0, role="coordinator")
        events = []
        watcher.watch_members(events.append)
        async with open_session(connect) as robot_session:
            robot_session.open_bus(42)
            await watcher_session.membership.wait_for(lambda m: 42 in m.robots(), timeout=1.0)
        await watcher_session.membership.wait_for(lambda m: 42 not in m.robots(), timeout=1.0)
        robot_events = [(e.node_id, e.joined) for e in events if e.role == "robot"]
        assert robot_events == [(42, True), (42, False)]


async def test_coordinator_alive_watches_the_coordinators_token_alone():
    """A process of many robots asks only whether its coordinator is alive: it must not
    receive every robot's token of the swarm (K processes x N robots events at joining)."""
    listen, connect = _configs("coordwatch")
    async with open_session(listen) as swarm_side, open_session(connect) as host:
        for robot_id in (1, 2, 3):
            swarm_side.open_bus(robot_id)
        assert host.coordinator_alive is False
        coordinator = swarm_side.open_bus(0, role="coordinator")
        await host.wait_coordinator(timeout=5)
        assert host.coordinator_alive
        assert host._membership.robot_count == 0  # no robot token was delivered
        await coordinator.aclose()
        await host.wait_coordinator(alive=False, timeout=5)
        # the full watch, asked for later, still sees everyone
        await host.membership.wait_for(lambda m: m.robot_count == 3, timeout=5)
        assert host.coordinator_alive is False


async def test_garbage_flood_is_counted_and_the_bus_keeps_working():
    listen, _ = _configs("garbage")
    rng = random.Random(1)
    async with open_session(listen) as session:
        robot = session.open_bus(5)
        control = session.open_bus(9)
        got = Collector()
        robot.subscribe(keys.family_pattern("garbage", Family.STATUS), got)
        key = keys.robot_key("garbage", Family.STATUS, 9)
        garbage = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
                   for _ in range(500)]
        for frame in garbage:
            session.put_raw(key, frame)
        # A valid frame after the flood, on the same key and publisher: once it is delivered,
        # every garbage frame before it has been judged.
        valid = StatusUpdate(battery=0.5, mode=RobotMode.ACTIVE, error_code=0)
        session.put_raw(key, encode(valid, 9, 1, time.time_ns()))
        items = await got.wait()
        assert robot.stats.rejected["malformed"] == sum(1 for g in garbage if not _decodes(g)) > 400
        assert items[-1].message.battery == 0.5
        # and the bus still carries typed traffic
        await control.publish(StatusUpdate(battery=0.25, mode=RobotMode.ACTIVE, error_code=0))
        items = await got.wait(2)
        assert items[-1].message.battery == 0.25


def _decodes(frame: bytes) -> bool:
    try:
        decode(frame)
    except Exception:
        return False
    return True


async def test_replayed_and_reordered_frames_are_rejected_as_stale():
    listen, _ = _configs("replay")
    async with open_session(listen) as session:
        robot = session.open_bus(5)
        got = Collector()
        robot.subscribe(keys.family_pattern("replay", Family.STATUS), got)
        key = keys.robot_key("replay", Family.STATUS, 9)
        msg = StatusUpdate(battery=0.9, mode=RobotMode.IDLE, error_code=0)
        now = time.time_ns()
        newer = encode(msg, 9, 2, now + 2_000)
        older = encode(msg, 9, 1, now + 1_000)
        barrier = encode(msg, 9, 3, now + 3_000)
        for frame in (newer, newer, older, barrier):
            session.put_raw(key, frame)
        items = await got.wait(2)
        assert [e.seq for e in items] == [2, 3]
        assert robot.stats.rejected["stale"] == 2


async def test_queryable_answers_a_query_from_another_session():
    listen, connect = _configs("query")
    async with open_session(listen) as a, open_session(connect) as b:
        server = a.open_bus(0, role="coordinator")
        server.declare_queryable(keys.state_key("query"), lambda: b"snapshot")
        client = b.open_bus(1)
        await client.session.membership.wait_for(lambda m: m.coordinator_alive, timeout=5)
        replies = await client.query(keys.state_key("query"), timeout=2.0)
        assert replies == [b"snapshot"]


async def test_a_closed_bus_refuses_to_publish_and_open_bus_closes_its_session():
    listen, _ = _configs("closed")
    async with open_bus(listen, node_id=3) as bus:
        session = bus.session
    assert bus.closed and session.closed
    with pytest.raises(TransportError):
        await bus.publish(StatusUpdate(battery=1.0, mode=RobotMode.IDLE, error_code=0))


async def test_a_taken_port_is_a_transport_error():
    listen, _ = _configs("taken")
    async with open_session(listen):
        with pytest.raises(TransportError, match=r"127\.0\.0\.1"):
            async with open_session(listen):
                pass


async def test_a_zenoh_json5_config_file_is_used_and_the_flags_override_it(tmp_path):
    import socket

    in_file, in_flag = free_port(), free_port()
    conf = tmp_path / "zenoh.json5"
    conf.write_text(
        "{\n  // a user's own Zenoh configuration\n"
        f'  mode: "peer",\n  listen: {{ endpoints: ["tcp/127.0.0.1:{in_file}"] }},\n'
        "  scouting: { multicast: { enabled: false } },\n}\n"
    )
    # The file alone: the session listens where the file says.
    async with open_session(SessionConfig(swarm="conf", config_file=str(conf))) as server:
        server.open_bus(1)
        client_conf = SessionConfig(swarm="conf", mode="client",
                                    connect=(f"tcp/127.0.0.1:{in_file}",))
        async with open_session(client_conf) as client:
            await client.membership.wait_for(lambda m: 1 in m.robots(), timeout=5)
    # A --listen flag wins over the file's endpoint (a file naming a port nobody used yet,
    # so that the probe below is not fooled by the TIME_WAIT of the first server's port).
    unused = free_port()
    conf.write_text(conf.read_text().replace(f":{in_file}", f":{unused}"))
    flag_endpoint = f"tcp/127.0.0.1:{in_flag}"
    flagged = SessionConfig(swarm="conf", config_file=str(conf), listen=(flag_endpoint,))
    async with open_session(flagged) as server:
        server.open_bus(2)
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", unused))  # the file's port stayed free
        client_conf = SessionConfig(swarm="conf", mode="client", connect=(flag_endpoint,))
        async with open_session(client_conf) as client:
            await client.membership.wait_for(lambda m: 2 in m.robots(), timeout=5)


async def test_a_bad_zenoh_config_is_a_config_error_naming_it(tmp_path):
    from qswarm_net.errors import ConfigError

    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: 42 ")
    with pytest.raises(ConfigError, match="config"):
        SessionConfig(config_file=str(bad)).to_zenoh()
    with pytest.raises(ConfigError, match="no such Zenoh config file"):
        SessionConfig(config_file=str(tmp_path / "missing.json5"))
    with pytest.raises(ConfigError, match="mode"):
        SessionConfig(mode="satellite")
    with pytest.raises(ConfigError, match="listen"):
        SessionConfig(listen=("127.0.0.1:7447",))
