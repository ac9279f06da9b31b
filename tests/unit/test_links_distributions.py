"""The delays and losses the shapers apply follow the models of links.md.

Every run is seeded, so a test gives the same verdict each time; each model CDF is written
here from the spec, not taken from the code under test. Significance level: 1 %.
"""

from __future__ import annotations

import asyncio
import dataclasses
import itertools
import math

import numpy as np
import pytest
import scipy.stats

from protocol import keys
from qswarm_net.links import (
    LinkProfile,
    LinkStats,
    LossConfig,
    Medium,
    RxShaper,
    TxShaper,
    profile,
)

from testkit import run_virtual

ALPHA = 0.01
N = 2500


def rx_delays(link: LinkProfile, n: int) -> list[float]:
    """Delays between receive() and deliver() of n frames, measured on the (virtual) clock."""

    async def main() -> list[float]:
        loop = asyncio.get_running_loop()
        rx = RxShaper(link, node_id=7, stats=LinkStats())
        delays: list[float] = []
        for i in range(n):
            t0 = loop.time()
            rx.receive(keys.robot_key("s", "quantum", 3), i.to_bytes(4, "little"), None,
                       lambda frame, t0=t0: delays.append(loop.time() - t0))
            await asyncio.sleep(1e-3)
        await asyncio.sleep(1e4)
        return delays

    return run_virtual(main())


def test_wifi_rx_latency_is_the_calibrated_lognormal() -> None:
    wifi = dataclasses.replace(profile("wifi"), loss=LossConfig(), seed=2024)
    delays = rx_delays(wifi, N)
    assert len(delays) == N
    # links.md: log-normal, median ~1.5 ms, p99 ~125 ms -> sigma = ln(125/1.5) / z_0.99
    sigma = math.log(125e-3 / 1.5e-3) / scipy.stats.norm.ppf(0.99)
    model = scipy.stats.lognorm(s=sigma, scale=1.5e-3)
    assert scipy.stats.kstest(delays, model.cdf).pvalue > ALPHA
    # the test can fail: a median of 2 ms is rejected
    wrong = scipy.stats.lognorm(s=sigma, scale=2.0e-3)
    assert scipy.stats.kstest(delays, wrong.cdf).pvalue < ALPHA


def test_ble_rx_latency_is_uniform_over_the_connection_interval() -> None:
    ble = dataclasses.replace(profile("ble"), seed=99)
    delays = rx_delays(ble, N)
    assert scipy.stats.kstest(delays, scipy.stats.uniform(0.0, 0.030).cdf).pvalue > ALPHA
    assert scipy.stats.kstest(delays, scipy.stats.uniform(0.0, 0.025).cdf).pvalue < ALPHA


def test_ble_access_waits_for_the_next_connection_event() -> None:
    ble = profile("ble")
    medium = Medium(ble, seed=4)
    rng = np.random.default_rng(8)
    ci = 0.030
    t = 0.0
    waits = []
    starts = []
    for _ in range(N):
        t += ci + rng.exponential(5 * ci)      # a new event each time: the last one closed
        acc = medium.access(t, ble.airtime(20), rng, node=1)
        waits.append(acc.start_s - t)
        starts.append(acc.start_s)
    assert scipy.stats.kstest(waits, scipy.stats.uniform(0.0, ci).cdf).pvalue > ALPHA
    # the node's events sit on one grid of period CI
    phase = (np.array(starts) - starts[0]) / ci
    assert np.allclose(phase, np.rint(phase), atol=1e-6)


def test_zigbee_tx_delay_is_the_csma_ca_backoff_plus_fixed_times() -> None:
    zigbee = dataclasses.replace(profile("zigbee"), loss=LossConfig(), seed=77)
    payload = 40

    async def main() -> list[float]:
        stats = LinkStats(keep_samples=N)
        tx = TxShaper(zigbee, Medium(zigbee), node_id=1, stats=stats)
        for _ in range(N):
            assert await tx.send(b"z" * payload, lambda p, a: None)
            await asyncio.sleep(0.01)          # the channel is idle at every arrival
        return stats.tx_delay.samples

    delays = np.array(run_virtual(main()))
    # 802.15.4 on an idle channel: random(0..2^macMinBE - 1) x 320 us backoff, CCA 128 us,
    # turnaround 192 us, the frame at 32 us/B with 47 B of overhead, turnaround + 11 B ACK.
    fixed = 128e-6 + 192e-6 + (payload + 47) * 32e-6 + 192e-6 + 11 * 32e-6
    slots = (delays - fixed) / 320e-6
    k = np.rint(slots)
    assert np.allclose(slots, k, atol=1e-6)
    counts = np.bincount(k.astype(int), minlength=8)
    assert counts.size == 8                     # never more than 7 backoff periods
    assert scipy.stats.chisquare(counts).pvalue > ALPHA   # uniform over 0..7


def md1_cdf(t: float, lam: float, d: float) -> float:
    """Erlang's M/D/1 waiting-time CDF: (1 - rho) sum_k [lam (kD - t)]^k / k! e^(-lam(kD - t))."""
    rho = lam * d
    total = 0.0
    for k in range(math.floor(t / d) + 1):
        x = lam * (k * d - t)
        total += x**k / math.factorial(k) * math.exp(-x)
    return (1.0 - rho) * total


def test_lora_tx_delay_is_airtime_plus_the_duty_cycle_queue() -> None:
    # One LoRa node under Poisson load: after a frame of airtime T it is silent
    # T (1/DC - 1), so it serves one frame per D = T / DC: an M/D/1 queue (rho = 0.5).
    lora = dataclasses.replace(profile("lora"), duty_cycle_max_wait_s=1e9, seed=31)
    air = lora.airtime(24)
    d = air / 0.01
    lam = 0.5 / d
    gaps = np.random.default_rng(5).exponential(1.0 / lam, N)

    async def main() -> tuple[list[float], list[float]]:
        loop = asyncio.get_running_loop()
        stats = LinkStats(keep_samples=N)
        tx = TxShaper(lora, Medium(lora), node_id=1, stats=stats, max_queue=N)
        arrivals: list[float] = []
        tasks = []
        for gap in gaps:
            await asyncio.sleep(float(gap))
            arrivals.append(loop.time())
            tasks.append(asyncio.create_task(tx.send(b"l" * 24, lambda p, a: None)))
        assert all(await asyncio.gather(*tasks))
        return arrivals, stats.tx_delay.samples

    arrivals, delays = run_virtual(main())
    waits = np.array(delays) - air
    # exactly Lindley's recursion W_n = max(0, W_(n-1) + D - A_n) on the same arrivals
    lindley = [0.0]
    for a, b in itertools.pairwise(arrivals):
        lindley.append(max(0.0, lindley[-1] + d - (b - a)))
    assert np.allclose(waits, lindley, atol=1e-6)
    # and distributed as M/D/1 says: P(W = 0) = 1 - rho, then Erlang's CDF
    idle = waits < 1e-9
    assert abs(idle.mean() - 0.5) < 0.05
    busy = waits[~idle]
    cond = np.vectorize(lambda t: (md1_cdf(t, lam, d) - 0.5) / 0.5)
    assert scipy.stats.kstest(busy, cond).pvalue > ALPHA
    wrong = np.vectorize(lambda t: (md1_cdf(t, 0.7 / d, d) - 0.3) / 0.7)
    assert scipy.stats.kstest(busy, wrong).pvalue < ALPHA


def loss_sequence(loss: LossConfig, n: int, seed: int, sources: int = 1) -> np.ndarray:
    link = LinkProfile(name="lossy", loss=loss, seed=seed)
    stats = LinkStats()
    rx = RxShaper(link, node_id=1, stats=stats)
    lost = np.zeros(n, dtype=bool)
    got: list[bytes] = []
    for i in range(n):
        before = len(got)
        rx.receive(f"src/{i % sources}", b"f", None, got.append)
        lost[i] = len(got) == before
    assert stats.drops["loss"] == int(lost.sum())
    return lost


def test_bernoulli_loss_rate_is_within_the_binomial_bound() -> None:
    p, n = 0.1, 20_000
    lost = loss_sequence(LossConfig(kind="bernoulli", p=p), n, seed=1)
    assert abs(lost.mean() - p) <= 4 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("name", ["wifi", "zigbee", "lora"])
def test_gilbert_elliott_loss_rate_and_bursts_follow_the_stationary_chain(name: str) -> None:
    cfg = profile(name).loss
    p, r = cfg.p, cfg.r
    n = 200_000
    lost = loss_sequence(cfg, n, seed=13)
    pi_bad = p / (p + r)                   # links.md: stationary P(Bad); h = 0, k = 1
    # a two-state chain's indicator: variance of the sum ~ n pi (1 - pi) (1 + l) / (1 - l),
    # l = 1 - p - r its second eigenvalue (binomial bound widened for the bursts)
    lam = 1.0 - p - r
    sd = math.sqrt(pi_bad * (1 - pi_bad) * (1 + lam) / (1 - lam) / n)
    assert abs(lost.mean() - pi_bad) <= 4 * sd
    # mean burst length 1 / r when h = 0
    edges = np.diff(np.concatenate(([0], lost.astype(int), [0])))
    bursts = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert bursts.mean() == pytest.approx(1.0 / r, rel=0.1)


def test_each_source_has_its_own_loss_chain() -> None:
    # Interleaving two sources must not shorten the bursts each of them sees.
    cfg = LossConfig(kind="gilbert-elliott", p=0.02, r=0.2, k=1.0, h=0.0)
    lost = loss_sequence(cfg, 100_000, seed=3, sources=2)
    for s in (0, 1):
        seq = lost[s::2].astype(int)
        edges = np.diff(np.concatenate(([0], seq, [0])))
        bursts = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
        assert bursts.mean() == pytest.approx(1.0 / 0.2, rel=0.15)


def fates(rx: RxShaper, sources: list[str]) -> dict[str, list[bool]]:
    out: dict[str, list[bool]] = {src: [] for src in set(sources)}
    for src in sources:
        got: list[bytes] = []
        rx.receive(src, b"f", None, got.append)
        out[src].append(not got)
    return out


def test_a_sources_losses_do_not_depend_on_other_sources_or_receivers() -> None:
    link = LinkProfile(name="lossy", loss=LossConfig(kind="bernoulli", p=0.3), seed=8)
    alone = fates(RxShaper(link, node_id=4, stats=LinkStats()), ["a"] * 500)
    mixed = fates(RxShaper(link, node_id=4, stats=LinkStats()), ["a", "b", "b"] * 500)
    assert mixed["a"] == alone["a"]                    # interleaving changes nothing
    assert mixed["b"][:500] != alone["a"]              # another source, another stream
    # two receivers of one node (two subscriptions) hearing different sources
    first = fates(RxShaper(link, node_id=4, stats=LinkStats()), ["x"] * 2000)["x"]
    second = fates(RxShaper(link, node_id=4, stats=LinkStats()), ["y"] * 2000)["y"]
    both = np.mean(np.array(first) & np.array(second))
    assert abs(both - 0.3 * 0.3) <= 4 * math.sqrt(0.09 * 0.91 / 2000)
