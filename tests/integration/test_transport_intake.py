"""The two intakes (callback, batched) and off-loop handlers, over real Zenoh sessions."""

from __future__ import annotations

import asyncio
import dataclasses
import threading
from contextlib import AsyncExitStack

import pytest

from protocol import Family, PositionUpdate, TaskClaim, encode, keys
from qswarm_net.errors import TransportError
from qswarm_net.links import LossConfig, profile
from qswarm_net.transport import SessionConfig, open_session

from testkit import Collector, free_port

pytestmark = pytest.mark.asyncio


async def _two_sessions(stack: AsyncExitStack, swarm: str):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    a = await stack.enter_async_context(
        open_session(SessionConfig(swarm=swarm, listen=(endpoint,))))
    b = await stack.enter_async_context(
        open_session(SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))))
    return a, b


async def wait_routed(session, key: str, family: Family, timeout: float = 10.0) -> None:
    """Wait until the session's own publisher on `key` (the one its buses send with) knows
    of a subscriber: frames put before that are not routed yet."""
    loop = asyncio.get_running_loop()
    seen = asyncio.Event()
    pub = session.publisher(key, family)
    listener = pub.declare_matching_listener(
        lambda status: status.matching and loop.call_soon_threadsafe(seen.set))
    try:
        if not pub.matching_status.matching:
            await asyncio.wait_for(seen.wait(), timeout)
    finally:
        listener.undeclare()


async def test_a_batched_subscription_gets_a_burst_in_order_and_still_rejects_bad_frames():
    swarm = "batched"
    async with AsyncExitStack() as stack:
        a, b = await _two_sessions(stack, swarm)
        sender, receiver = a.open_bus(1), b.open_bus(2)
        inbox = Collector()
        sub = receiver.subscribe(keys.family_pattern(swarm, Family.TASK), inbox, batched=True)
        key = keys.robot_key(swarm, Family.TASK, 1)
        await wait_routed(a, key, Family.TASK)
        for i in range(2000):
            sender.send(TaskClaim(task_id=i, cost=1.0))
        items = await inbox.wait(2000, timeout=10.0)
        assert [env.message.task_id for env in items] == list(range(2000))
        assert all(k == key for _, k in inbox.calls)
        assert all(t is threading.main_thread() for t in inbox.threads)  # handlers on the loop
        # A malformed frame and a replayed old one: counted, not delivered.
        a.put_raw(key, b"\xc1 not a frame")
        oldest = items[0].stamp_ns - 1  # older than all of them, within the age window
        replay = encode(TaskClaim(task_id=1999, cost=1.0), 1, 0, oldest)
        a.put_raw(key, replay)
        sender.send(TaskClaim(task_id=5000, cost=1.0))
        items = await inbox.wait(2001, timeout=10.0)
        assert items[-1].message.task_id == 5000 and len(items) == 2001
        assert receiver.stats.rejected["malformed"] == 1
        assert receiver.stats.rejected["stale"] == 1
        assert receiver.stats.delivered["task"] == 2001
        intake = [t for t in threading.enumerate() if t.name.startswith("qswarm-intake")]
        assert len(intake) == 1
        sub.close()
        intake[0].join(timeout=5)
        assert not intake[0].is_alive()  # closing the last receiver ends the intake thread


async def test_a_threadsafe_handler_runs_off_the_loop_and_can_answer():
    swarm = "offloop"
    async with AsyncExitStack() as stack:
        a, b = await _two_sessions(stack, swarm)
        ping, pong = a.open_bus(1), b.open_bus(2)
        seen = Collector()

        def answer(env, key):
            seen(env, key)
            pong.send(PositionUpdate(x=env.message.x + 1, y=0.0, heading=0.0))

        pong.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, 1), answer, threadsafe=True)
        back = Collector()
        ping.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, 2), back)
        await wait_routed(a, keys.robot_key(swarm, Family.LOCALIZATION, 1), Family.LOCALIZATION)
        await wait_routed(b, keys.robot_key(swarm, Family.LOCALIZATION, 2), Family.LOCALIZATION)
        ping.send(PositionUpdate(x=1.0, y=0.0, heading=0.0))
        (env,) = await back.wait(1, timeout=10.0)
        assert env.message.x == 2.0 and env.sender == 2
        assert seen.threads[0] is not threading.main_thread()  # it ran on Zenoh's thread
        assert pong.stats.delivered["localization"] == 1 and pong.stats.sent["localization"] == 1
        # Bad input is still counted off the loop; a fresh frame behind it still answers.
        key = keys.robot_key(swarm, Family.LOCALIZATION, 1)
        a.put_raw(key, b"garbage")
        older = seen.items[0].stamp_ns - 1  # a replay: older than what ping sent
        a.put_raw(key, encode(PositionUpdate(x=0.0, y=0.0, heading=0.0), 1, 0, older))
        ping.send(PositionUpdate(x=5.0, y=0.0, heading=0.0))
        items = await back.wait(2, timeout=10.0)
        assert items[-1].message.x == 6.0
        assert pong.stats.rejected["malformed"] == 1 and pong.stats.rejected["stale"] == 1
        assert pong.stats.delivered["localization"] == 2


async def test_a_threadsafe_handler_on_a_shaped_link_runs_on_the_loop_through_the_shaper():
    swarm = "offshaped"
    link = dataclasses.replace(profile("wifi"), loss=LossConfig(), seed=3)  # no loss
    async with AsyncExitStack() as stack:
        a, b = await _two_sessions(stack, swarm)
        sender = a.open_bus(1, link=link)
        receiver = b.open_bus(2, link=link, keep_link_samples=10)
        inbox = Collector()
        receiver.subscribe(keys.family_pattern(swarm, Family.TASK), inbox, threadsafe=True)
        await wait_routed(a, keys.robot_key(swarm, Family.TASK, 1), Family.TASK)
        await sender.publish(TaskClaim(task_id=7, cost=1.0))
        (env,) = await inbox.wait(1, timeout=10.0)
        assert env.message.task_id == 7
        assert inbox.threads[0] is threading.main_thread()
        assert len(receiver.link_stats.rx_delay.samples) == 1  # the receive shaper saw it


async def test_an_async_handler_cannot_be_threadsafe():
    async with AsyncExitStack() as stack:
        a, _ = await _two_sessions(stack, "offasync")
        bus = a.open_bus(1)

        async def handler(env, key):
            return None

        with pytest.raises(TransportError, match="threadsafe"):
            bus.subscribe(keys.family_pattern("offasync", Family.TASK), handler, threadsafe=True)
