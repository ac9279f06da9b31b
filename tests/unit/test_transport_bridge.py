"""ThreadBridge: a bounded hand-over from other threads into the event loop."""

from __future__ import annotations

import asyncio
import threading

import pytest

from qswarm_net.transport import ThreadBridge

from testkit import Collector

pytestmark = pytest.mark.asyncio


async def test_items_from_another_thread_arrive_in_order_and_overflow_is_counted():
    sink = Collector()  # the bridge's dispatch
    bridge = ThreadBridge(asyncio.get_running_loop(), sink, capacity=5)

    def producer() -> None:
        bridge.push_many([1, 2, 3])
        bridge.push(4)
        bridge.push_many([5, 6, 7])  # only 5 fits below the capacity

    thread = threading.Thread(target=producer)
    thread.start()
    thread.join()
    assert await sink.wait(5) == [1, 2, 3, 4, 5]
    assert bridge.dropped == 2 and bridge.passed == 5
    bridge.push_many([8, 9])  # room again once drained
    assert (await sink.wait(7))[5:] == [8, 9]
    assert all(t is threading.main_thread() for t in sink.threads)  # on the loop


async def test_a_closed_bridge_drops_and_counts_everything():
    sink = Collector()  # the bridge's dispatch
    bridge = ThreadBridge(asyncio.get_running_loop(), sink, capacity=10)
    bridge.push_many([1, 2])
    bridge.close()  # before the loop drained them: discarded, counted
    bridge.push(3)
    await asyncio.sleep(0)  # the drain scheduled by the first push runs now, and finds nothing
    assert sink.items == []
    assert bridge.dropped == 3
