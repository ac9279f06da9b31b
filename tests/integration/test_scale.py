"""Thousands of robots in one process: joining, the mission start, every robot every round."""

from __future__ import annotations

import asyncio

import pytest

from coordinator import Coordinator, CoordinatorConfig
from protocol import Family, PositionUpdate, keys
from qswarm_net.errors import JoinTimeoutError
from qswarm_net.swarm import Mission, run_swarm
from qswarm_net.transport import SessionConfig, _session, open_session

from testkit import Collector, free_port

pytestmark = pytest.mark.asyncio


def _session_config(swarm: str, **options) -> SessionConfig:
    return SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",), **options)


async def test_two_thousand_robots_run_two_rounds_with_every_robot_reporting():
    mission = Mission.checked(robots=2000, link="ideal", strategy="cptp", iterations=2,
                              tolerance=0.0, swarm="scale2k", join_timeout=120.0)
    result = await run_swarm(mission, session=_session_config("scale2k"))
    assert [r["round"] for r in result.rounds] == [0, 1, 2]
    assert all(r["reports"] == 2000 and r["missing"] == 0 for r in result.rounds)
    assert len(result.members) == 2000
    assert result.messages["rejected"] == 0


async def test_a_mission_without_every_expected_robot_fails_and_names_how_many_came():
    async with open_session(_session_config("scalejoin")) as session:
        robot = session.open_bus(1)  # the one robot there is; three are expected
        bus = session.open_bus(0, role="coordinator")
        coordinator = Coordinator(bus, CoordinatorConfig(strategy="cptp", expected_robots=3,
                                                         join_timeout_s=0.3))
        with pytest.raises(JoinTimeoutError) as caught:
            await asyncio.wait_for(coordinator.run(), 10)
        assert (caught.value.joined, caught.value.expected) == (1, 3)
        assert "only 1 of the 3 expected robots" in str(caught.value)
        assert caught.value.exit_code == 3
        assert coordinator.rounds == []  # no mission started
        await robot.aclose()


@pytest.mark.parametrize("grouped", [True, False])
async def test_exact_keys_get_their_own_frames_grouped_or_not(grouped, monkeypatch):
    monkeypatch.setattr(_session, "PUBLISHER_LIMIT", 1)  # the second key is sent by KeyPut
    swarm = f"scalegroup{int(grouped)}"
    async with open_session(_session_config(swarm, group_subscriptions=grouped)) as session:
        senders = {i: session.open_bus(i) for i in (3, 4, 5)}
        listener = session.open_bus(9)
        inboxes = {i: Collector(keep=lambda env, key: key) for i in (3, 4)}
        subs = [listener.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, i), inboxes[i])
                for i in (3, 4)]
        wildcard = Collector(keep=lambda env, key: key)
        listener.subscribe(keys.family_pattern(swarm, Family.LOCALIZATION), wildcard)
        for i in (5, 3, 4, 4):
            senders[i].send(PositionUpdate(float(i), 0.0, 0.0))
        assert await wildcard.wait(4) == [keys.robot_key(swarm, Family.LOCALIZATION, i)
                                          for i in (5, 3, 4, 4)]
        assert await inboxes[3].wait(1) == [keys.robot_key(swarm, Family.LOCALIZATION, 3)]
        assert len(await inboxes[4].wait(2)) == 2
        assert len(inboxes[3].items) == 1  # nothing of 4 or 5
        groups = session._groups
        assert bool(groups) is grouped
        for sub in subs:
            sub.close()
        assert not session._groups  # the family's subscriber went with its last key
        senders[3].send(PositionUpdate(3.0, 1.0, 0.0))
        assert len(await wildcard.wait(5)) == 5
        assert len(inboxes[3].items) == 1
