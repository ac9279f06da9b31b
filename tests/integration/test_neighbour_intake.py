"""Neighbour traffic: a session hears over Zenoh only the keys its nodes listen to whose
senders are elsewhere, and its own nodes' frames reach its receivers from the put."""

from __future__ import annotations

import pytest

from protocol import Family, PositionUpdate, keys
from qswarm_net.swarm import ring_neighbours
from qswarm_net.transport import SessionConfig, open_session

from testkit import Collector, free_port, wait_matching

pytestmark = pytest.mark.asyncio

IDS = range(1, 21)
HERE, THERE = range(1, 11), range(11, 21)


def _configs(swarm: str) -> tuple[SessionConfig, SessionConfig]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    return (SessionConfig(swarm=swarm, listen=(endpoint,)),
            SessionConfig(swarm=swarm, connect=(endpoint,)))


def _listen(session, ids, heard: dict[int, Collector]) -> None:
    """Each robot of `ids` on `session` listens to its two ring neighbours' positions."""
    for robot in ids:
        bus = session.open_bus(robot)
        for j in ring_neighbours(robot, IDS, 2):
            inbox = heard.setdefault(robot, Collector(keep=lambda env, key: env.sender))
            bus.subscribe(keys.robot_key(session.swarm, Family.LOCALIZATION, j), inbox)


async def test_a_session_hears_over_zenoh_exactly_the_neighbours_beyond_it():
    swarm = "neighbourintake"
    here_config, there_config = _configs(swarm)
    async with open_session(here_config) as here, open_session(there_config) as there:
        heard_here: dict[int, Collector] = {}
        heard_there: dict[int, Collector] = {}
        _listen(here, HERE, heard_here)
        _listen(there, THERE, heard_there)
        # over there, only robots 1 and 10 are heard (by 20 and 11): two subscribers
        assert there.intake_counts()["subscribers"] == 2
        for robot in (1, 10):
            await wait_matching(here, keys.robot_key(swarm, Family.LOCALIZATION, robot))
        buses = {bus.node_id: bus for bus in here._buses}
        # the unheard robots first: one transport, one priority, so had any of their
        # frames gone over, it would be there before those of 1 and 10
        for robot in (*range(2, 10), 1, 10):
            buses[robot].send(PositionUpdate(float(robot), 0.0, 0.0))
        assert await heard_there[11].wait(1) == [10]
        assert await heard_there[20].wait(1) == [1]
        counts = there.intake_counts()
        assert (counts["remote"], counts["unheard"], counts["local"]) == (2, 0, 0)
        for robot in range(12, 20):
            assert heard_there[robot].items == []
        # every robot here heard its neighbours here, straight from their puts
        for robot in range(2, 10):
            assert sorted(await heard_here[robot].wait(2)) == [robot - 1, robot + 1]
        assert await heard_here[1].wait(1) == [2]
        assert await heard_here[10].wait(1) == [9]
        assert here.intake_counts()["local"] == 10
        assert here.intake_counts()["remote"] == 0
        # robot 1 leaves this session: robot 2 here now hears it from wherever it is
        assert here.intake_counts()["subscribers"] == 2  # robots 11 and 20, over there
        await buses[1].aclose()  # (robot 20 is heard by nobody here now: one less)
        assert here.intake_counts()["subscribers"] == 2
        moved = there.open_bus(1)
        await wait_matching(there, keys.robot_key(swarm, Family.LOCALIZATION, 1))
        moved.send(PositionUpdate(1.0, 1.0, 0.0))
        assert sorted(await heard_here[2].wait(3)) == [1, 1, 3]


async def test_past_its_exact_keys_a_group_takes_the_family_wildcard(monkeypatch):
    from qswarm_net.transport import _intake

    monkeypatch.setattr(_intake, "EXACT_KEYS", 2)
    swarm = "neighbourwide"
    here_config, there_config = _configs(swarm)
    async with open_session(here_config) as here, open_session(there_config) as there:
        senders = {robot: here.open_bus(robot) for robot in (1, 2, 3, 4)}
        listener = there.open_bus(50)
        inbox = Collector(keep=lambda env, key: env.sender)
        subs = [listener.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, j), inbox)
                for j in (1, 2)]
        assert there.intake_counts()["subscribers"] == 2
        subs.append(listener.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, 3), inbox))
        assert there.intake_counts()["subscribers"] == 1  # the wildcard, in place of three
        await wait_matching(here, keys.robot_key(swarm, Family.LOCALIZATION, 3))
        for robot in (4, 1, 2, 3):
            senders[robot].send(PositionUpdate(float(robot), 0.0, 0.0))
        assert await inbox.wait(3) == [1, 2, 3]
        counts = there.intake_counts()
        assert (counts["remote"], counts["unheard"]) == (3, 1)  # robot 4's, dropped
        for sub in subs:
            sub.close()
        assert there.intake_counts()["subscribers"] == 0
