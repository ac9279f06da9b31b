"""The link shaping a user gets over real Zenoh is the delay the shaper says it applied."""

from __future__ import annotations

import asyncio
import dataclasses
import time
from contextlib import AsyncExitStack

import numpy as np
import pytest

from protocol import Family, TaskClaim, keys
from qswarm_net.links import LossConfig, profile
from qswarm_net.transport import SessionConfig, open_session

from testkit import free_port

pytestmark = pytest.mark.asyncio

FRAMES = 200


class _Link:
    """A sender and a receiver bus on two sessions, over one link profile."""

    def __init__(self, link, swarm: str) -> None:
        self.link, self.swarm = link, swarm
        self.arrived = asyncio.Event()
        self.times: list[int] = []
        self.measured: list[float] = []

    async def open(self, stack: AsyncExitStack) -> None:
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        listen = SessionConfig(swarm=self.swarm, listen=(endpoint,))
        connect = SessionConfig(swarm=self.swarm, mode="client", connect=(endpoint,))
        sa = await stack.enter_async_context(open_session(listen))
        sb = await stack.enter_async_context(open_session(connect))
        self.sender = sa.open_bus(1, link=self.link, keep_link_samples=FRAMES + 100)
        self.receiver = sb.open_bus(2, link=self.link, keep_link_samples=FRAMES + 100)

        def on_claim(env, key):
            self.times.append(time.perf_counter_ns())
            self.arrived.set()

        self.receiver.subscribe(keys.family_pattern(self.swarm, Family.TASK), on_claim)
        await self.receiver.wait_members(2, timeout=5)
        # Wait until the subscription reached the sender's session: probe until one arrives.
        async with asyncio.timeout(5):
            while not self.times:
                await self.sender.publish(TaskClaim(task_id=0, cost=0.0))
                try:
                    await asyncio.wait_for(self.arrived.wait(), 0.2)
                except TimeoutError:
                    pass
        self._tx0 = len(self.sender.link_stats.tx_delay.samples)
        self._rx0 = len(self.receiver.link_stats.rx_delay.samples)

    async def one_frame(self, i: int) -> None:
        """Send one frame, wait for it, keep its publish->handler delay (seconds)."""
        self.arrived.clear()
        before = len(self.times)
        t0 = time.perf_counter_ns()
        await self.sender.publish(TaskClaim(task_id=i + 1, cost=1.0))
        await asyncio.wait_for(self.arrived.wait(), 5)
        assert len(self.times) == before + 1
        self.measured.append((self.times[-1] - t0) / 1e9)

    def applied(self) -> tuple[np.ndarray, np.ndarray]:
        """The TX and RX delays the shaper applied to the measured frames, seconds."""
        tx = self.sender.link_stats.tx_delay.samples[self._tx0:self._tx0 + FRAMES]
        rx = self.receiver.link_stats.rx_delay.samples[self._rx0:self._rx0 + FRAMES]
        return np.array(tx), np.array(rx)


async def test_measured_delay_is_applied_delay_plus_the_ideal_links_own():
    # Wi-Fi without loss, so every frame arrives and applied delays pair with measured ones.
    ideal = _Link(profile("ideal"), "shape-ideal")
    wifi = _Link(dataclasses.replace(profile("wifi"), loss=LossConfig(), seed=3), "shape-wifi")
    async with AsyncExitStack() as stack:
        await ideal.open(stack)
        await wifi.open(stack)
        # Interleaved, so that both links see the same host conditions over time.
        for i in range(FRAMES):
            await ideal.one_frame(i)
            await wifi.one_frame(i)
        tx, rx = wifi.applied()
    ideal_delay, measured = np.array(ideal.measured), np.array(wifi.measured)
    assert len(tx) == len(rx) == FRAMES
    applied = tx + rx
    # The shaper applied the model: Wi-Fi's latency beyond airtime has a 1.5 ms median.
    assert np.median(rx) == pytest.approx(wifi.link.latency.median_s, rel=0.5)
    overhead = measured - applied
    tolerance = np.percentile(ideal_delay, 99)
    assert abs(np.median(overhead) - np.median(ideal_delay)) <= tolerance, (
        f"median overhead {np.median(overhead) * 1e3:.3f} ms vs ideal median "
        f"{np.median(ideal_delay) * 1e3:.3f} ms (ideal p99 {tolerance * 1e3:.3f} ms)"
    )
    # Timers aim early by the loop's median lateness: no frame is much early either.
    assert np.percentile(measured - applied, 5) > -1e-3
