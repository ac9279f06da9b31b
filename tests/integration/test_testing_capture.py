"""The test toolkit's typed view of a swarm: capture, expect and publish."""

from __future__ import annotations

import pytest

from protocol import MixingUpdate, StateReport, TargetCloud, TaskAnnounce
from qswarm_net.testing import SwarmHandle, SwarmTimeoutError

pytestmark = pytest.mark.asyncio


async def test_capture_keeps_what_the_swarm_says_while_the_block_runs():
    async with SwarmHandle(3, seed=1) as swarm:
        async with swarm.capture(StateReport) as reports:
            await swarm.run_rounds(2)
        async with swarm.capture("update/all") as updates:  # a round's update goes after it
            await swarm.run_rounds(2)
        assert {env.sender for env in reports} == {1, 2, 3}
        assert all(isinstance(env.message, StateReport) for env in reports)
        kinds = {type(env.message) for env in updates}
        assert kinds == {MixingUpdate, TargetCloud}  # what travels on update/all
        count = len(reports)
        await swarm.run_rounds(1)
        assert len(reports) == count  # the block is over: nothing more


async def test_expect_waits_for_one_kind_from_one_sender():
    async with SwarmHandle(3, seed=1) as swarm:
        env = await swarm.expect(StateReport, sender=2, within=10.0)
        assert env.sender == 2 and isinstance(env.message, StateReport)
        with pytest.raises(SwarmTimeoutError):
            await swarm.expect(StateReport, sender=9, within=0.3)


async def test_a_published_message_reaches_the_robots_typed():
    async with SwarmHandle(2, seed=1) as swarm:
        await swarm.run_rounds(1)
        async with swarm.capture(TaskAnnounce) as heard:
            swarm.publish(TaskAnnounce(7, 2.0, 3.0, 1, 0.0), sender=0)
            await swarm.wait_until(lambda: any(a.tasks.heard_of_any for a in
                                               swarm.agents.values()), timeout=10.0,
                                   what="the robots to hear the task")
        assert heard and heard[0].sender == 0 and heard[0].message.task_id == 7
