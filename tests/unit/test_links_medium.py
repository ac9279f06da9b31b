"""The shared medium: pure ALOHA, 802.11 DCF and 802.15.4 CSMA-CA, alone and under load."""

from __future__ import annotations

import asyncio
import dataclasses
import math
from typing import Any

import numpy as np
import pytest
import scipy.optimize

from qswarm_net.links import (
    LinkProfile,
    LinkStats,
    LossConfig,
    Medium,
    MediumConfig,
    TxShaper,
    profile,
)

from testkit import run_virtual


class FixedDraws:
    """A stand-in generator whose random() returns given values in turn (then the last)."""

    def __init__(self, *values: float) -> None:
        self.values = list(values)

    def random(self) -> float:
        return self.values.pop(0) if len(self.values) > 1 else self.values[0]


def aloha_profile(channels: int = 1) -> LinkProfile:
    return dataclasses.replace(profile("lora"), medium=MediumConfig(kind="aloha",
                                                                    channels=channels))


@pytest.mark.parametrize("g", [0.1, 0.5, 1.0])
def test_pure_aloha_delivers_e_to_the_minus_2g(g: float) -> None:
    # Poisson arrivals of frames of airtime T at offered load G (frames per T), modelled
    # time only: each frame registers at its start and is judged after everyone has.
    medium = Medium(aloha_profile())
    rng = np.random.default_rng(42)
    airtime, n = 1.0, 20_000
    starts = np.cumsum(rng.exponential(airtime / g, n))
    grants = [medium.access(float(t), airtime, rng) for t in starts]
    delivered = sum(not medium.end(acc) for acc in grants) / n
    assert delivered == pytest.approx(math.exp(-2 * g), abs=0.02)
    assert medium.stats.collisions == sum(acc.collided for acc in grants)


def test_aloha_frames_on_different_channels_do_not_collide() -> None:
    medium = Medium(aloha_profile(channels=3))
    a = medium.access(0.0, 1.0, FixedDraws(0.1))     # channel 0
    b = medium.access(0.5, 1.0, FixedDraws(0.5))     # channel 1
    c = medium.access(0.7, 1.0, FixedDraws(0.2))     # channel 0: overlaps a
    assert (a.channel, b.channel, c.channel) == (0, 1, 0)
    assert (medium.end(a), medium.end(b), medium.end(c)) == (True, False, True)


def test_dcf_sends_at_once_on_an_idle_channel_and_defers_on_a_busy_one() -> None:
    wifi = profile("wifi")
    m = wifi.medium
    medium = Medium(wifi)
    air = 100e-6
    first = medium.access(0.0, air, FixedDraws(0.0))
    assert first.start_s == 0.0 and first.end_s == pytest.approx(air + m.ack_s)
    # arriving while it is on air: wait for idle + DIFS + k slots (k = floor(0.5 * 16) = 8)
    second = medium.access(50e-6, air, FixedDraws(0.5))
    assert second.start_s == pytest.approx(first.end_s + m.difs_s + 8 * m.slot_s)
    assert not medium.end(first) and not medium.end(second)


def test_dcf_stations_that_pick_the_same_slot_collide_and_others_do_not() -> None:
    wifi = profile("wifi")
    medium = Medium(wifi)
    air = 100e-6
    busy = medium.access(0.0, air, FixedDraws(0.0))
    b = medium.access(10e-6, air, FixedDraws(0.25))   # k = 4
    c = medium.access(20e-6, air, FixedDraws(0.25))   # k = 4: the same slot
    d = medium.access(30e-6, air, FixedDraws(0.75))   # k = 12: hears them, waits after
    assert b.start_s == c.start_s
    assert medium.end(b) and medium.end(c)
    assert not medium.end(busy) and not medium.end(d)
    assert d.start_s >= max(b.end_s, c.end_s) + wifi.medium.difs_s - 1e-12


def test_dcf_sender_that_would_go_first_preempts_a_frame_not_yet_on_air() -> None:
    wifi = profile("wifi")
    m = wifi.medium
    medium = Medium(wifi)
    air = 100e-6
    busy = medium.access(0.0, air, FixedDraws(0.0))
    a = medium.access(10e-6, air, FixedDraws(0.5))    # k = 8 after the busy frame
    woken: list[bool] = []
    a.waker = lambda: woken.append(True)
    b = medium.access(20e-6, air, FixedDraws(0.0))    # k = 0: it goes first, a hears it
    assert b.start_s == pytest.approx(busy.end_s + m.difs_s)
    assert a.preempted and woken == [True]
    assert a.preempted_at == b.start_s
    again = medium.resume(a, FixedDraws(0.99))         # keeps its 8 slots, no new draw
    assert again.start_s == pytest.approx(b.end_s + m.difs_s + 8 * m.slot_s)
    assert not any(medium.end(x) for x in (busy, b, again))
    with pytest.raises(ValueError):
        medium.resume(b, FixedDraws(0.0))


def bianchi_collision_probability(n: int, w: int, m: int) -> float:
    """Bianchi (2000): p = 1 - (1 - tau)^(n-1), tau = 2(1-2p) / ((1-2p)(W+1) + pW(1-(2p)^m))."""
    def gap(p: float) -> float:
        tau = 2 * (1 - 2 * p) / ((1 - 2 * p) * (w + 1) + p * w * (1 - (2 * p) ** m))
        return p - (1 - (1 - tau) ** (n - 1))
    return float(scipy.optimize.brentq(gap, 1e-9, 0.5 - 1e-9))


@pytest.mark.parametrize("payload", [100, 1000])
@pytest.mark.parametrize("n", [5, 10])
def test_saturated_dcf_collides_about_as_often_as_bianchi_says(n: int, payload: int) -> None:
    # n senders that always have a frame: the share of transmissions that collide.
    # The medium decides each frame when its sender reaches it (no full event
    # simulation), so allow a broad band around Bianchi's fixed point.
    wifi = dataclasses.replace(lossless("wifi"), seed=n)
    grants: list[Any] = []

    async def main() -> None:
        medium = Medium(wifi)
        access, resume = medium.access, medium.resume

        def spy_access(*args: Any, **kwargs: Any) -> Any:
            grants.append(access(*args, **kwargs))
            return grants[-1]

        def spy_resume(*args: Any, **kwargs: Any) -> Any:
            grants.append(resume(*args, **kwargs))
            return grants[-1]

        medium.access = spy_access  # type: ignore[method-assign]
        medium.resume = spy_resume  # type: ignore[method-assign]
        shapers = [TxShaper(wifi, medium, node_id=i, stats=LinkStats()) for i in range(n)]

        async def saturated(tx: TxShaper, start: float) -> None:
            await asyncio.sleep(start)
            for _ in range(2000 // n):
                await tx.send(b"s" * payload, lambda p, a: None)

        await asyncio.gather(*(saturated(tx, 1e-5 * i) for i, tx in enumerate(shapers)))

    run_virtual(main())
    aired = [g for g in grants if not g.preempted]
    measured = sum(g.collided for g in aired) / len(aired)
    # CW 15..1023: W = 16, m = 6 doublings
    expected = bianchi_collision_probability(n, 16, 6)
    assert 0.6 * expected < measured < 1.5 * expected


def test_csma_ca_backs_off_on_a_busy_cca_and_gives_up_after_max_backoffs() -> None:
    zigbee = profile("zigbee")
    m = zigbee.medium
    medium = Medium(zigbee)
    long_frame = medium.access(0.0, 1.0, FixedDraws(0.0))    # 1 s on air
    t0 = long_frame.start_s + 1e-3
    busy = medium.access(t0, 1e-3, FixedDraws(0.0))         # no backoff: 5 busy CCAs
    assert busy.outcome == "channel_busy"
    assert busy.attempts == m.max_backoffs + 1
    assert busy.end_s == pytest.approx(t0 + (m.max_backoffs + 1) * m.cca_s)


def test_csma_ca_senders_blind_to_each_other_collide() -> None:
    zigbee = profile("zigbee")
    m = zigbee.medium
    medium = Medium(zigbee)
    a = medium.access(0.0, 2e-3, FixedDraws(0.0))
    # b does its CCA while a is still turning around: both transmit
    b = medium.access(m.cca_s + 10e-6, 2e-3, FixedDraws(0.0))
    assert a.start_s == pytest.approx(m.cca_s + m.turnaround_s)
    assert medium.end(a) and medium.end(b)
    # c's CCA falls inside a's frame: it backs off and goes later
    c = medium.access(1e-3, 2e-3, FixedDraws(0.0, 0.99))
    assert c.attempts == 2 and not medium.end(c)


def load_run(link: LinkProfile, g: float, *, nodes: int = 20, frames: int = 1500,
             payload: int = 50, seed: int = 1) -> tuple[float, float, LinkStats]:
    """Offered load G (frames per airtime) of Poisson traffic from `nodes` senders.

    Returns (fraction delivered, mean access delay beyond airtime + ACK, merged stats).
    """
    airtime = link.airtime(payload)
    rate = g / airtime / nodes
    if rate <= 0:
        raise ValueError("load must be > 0")
    horizon = frames / (rate * nodes)      # every node sends for the same modelled time
    link = dataclasses.replace(link, seed=seed)
    offered = 0

    async def node(tx: TxShaper, rng: np.random.Generator) -> None:
        nonlocal offered
        loop = asyncio.get_running_loop()
        tasks = []
        while True:
            await asyncio.sleep(float(rng.exponential(1.0 / rate)))
            if loop.time() > horizon:
                break
            offered += 1
            tasks.append(asyncio.create_task(tx.send(b"p" * payload, lambda p, a: None)))
        await asyncio.gather(*tasks)

    async def main() -> list[LinkStats]:
        medium = Medium(link)
        shapers = [TxShaper(link, medium, node_id=i, stats=LinkStats(), max_queue=1000)
                   for i in range(nodes)]
        rngs = np.random.default_rng(seed).spawn(nodes)
        await asyncio.gather(*(node(tx, r) for tx, r in zip(shapers, rngs, strict=True)))
        return [tx.stats for tx in shapers]

    stats = LinkStats.merged(run_virtual(main()))
    delivered = stats.frames_sent / offered
    access = stats.tx_delay.mean - airtime - link.medium.ack_s
    return delivered, access, stats


def lossless(name: str) -> LinkProfile:
    return dataclasses.replace(profile(name), loss=LossConfig())


def test_csma_delivers_more_than_aloha_at_the_same_load() -> None:
    g = 0.5
    aloha = dataclasses.replace(lossless("zigbee"), medium=MediumConfig(kind="aloha"),
                                retries=0)
    aloha_delivered, _, _ = load_run(aloha, g, frames=3000)
    # (slightly above e^(-2G): a node's own frames queue behind each other, never overlap)
    assert aloha_delivered == pytest.approx(math.exp(-2 * g), abs=0.04)
    csma_delivered, _, stats = load_run(lossless("zigbee"), g)
    assert csma_delivered > aloha_delivered + 0.3
    assert stats.drops["collision"] < 0.02 * stats.frames_sent


@pytest.mark.parametrize("name", ["zigbee", "wifi"])
def test_csma_access_delay_grows_with_load(name: str) -> None:
    # Load as a share of the channel time one exchange takes (access + airtime + ACK):
    # for small Wi-Fi frames the DCF overheads, not the airtime, fill the channel.
    link = lossless(name)
    exchange_rate = link.medium_capacity(50)
    delays = []
    for share in (0.1, 0.4, 0.7):
        g = share * exchange_rate * link.airtime(50)
        delivered, access, _ = load_run(link, g)
        delays.append(access)
        assert delivered > 0.6
    assert delays[0] < delays[1] < delays[2]
    assert delays[2] > 1.5 * delays[0]


def test_csma_ca_drops_frames_as_channel_busy_when_saturated() -> None:
    _, _, stats = load_run(lossless("zigbee"), 3.0, frames=1000)
    assert stats.drops["channel_busy"] > 0
    _, _, wifi = load_run(lossless("wifi"), 3.0, frames=1000)
    assert wifi.drops["channel_busy"] == 0       # 802.11 DCF waits, it never gives up
