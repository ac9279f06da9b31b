"""The coordinator's wait for its robots: as long as they keep joining, however long the
whole swarm takes, and no longer than the join timeout once they stop."""

from __future__ import annotations

import asyncio

import pytest

from qswarm_net.transport import Membership

pytestmark = pytest.mark.asyncio

GAP_S = 0.02     # between two joins
STALL_S = 0.5    # the join timeout: 25 gaps


def _join_one_by_one(members: Membership, ids: range) -> None:
    loop = asyncio.get_running_loop()
    for n, robot_id in enumerate(ids, start=1):
        loop.call_later(n * GAP_S, members.update, "robot", robot_id, True)


async def test_a_swarm_that_keeps_joining_is_waited_for_past_the_join_timeout():
    members = Membership()
    _join_one_by_one(members, range(1, 61))  # 60 joins: 1.2 s, over twice the timeout
    loop = asyncio.get_running_loop()
    started = loop.time()
    await members.wait_joining(60, STALL_S)
    assert members.robot_count == 60 and loop.time() - started > STALL_S


async def test_a_swarm_that_stops_joining_times_out_with_whom_it_has():
    members = Membership()
    _join_one_by_one(members, range(1, 4))
    with pytest.raises(TimeoutError):
        await members.wait_joining(5, STALL_S)
    assert members.robot_count == 3


async def test_robots_already_there_are_no_wait():
    members = Membership()
    for robot_id in (1, 2):
        members.update("robot", robot_id, True)
    await members.wait_joining(2, STALL_S)
