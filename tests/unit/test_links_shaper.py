"""TxShaper and RxShaper: fast path, FIFO, queue, duty cycle, fragments, time scale, close."""

from __future__ import annotations

import asyncio
import dataclasses
import itertools
from typing import Any

import pytest

from protocol import keys
from qswarm_net.errors import LinkError, ProtocolError
from qswarm_net.links import (
    FRAGMENT_HEADER_BYTES,
    LatencyConfig,
    LinkProfile,
    LinkStats,
    LossConfig,
    Medium,
    RxShaper,
    TxShaper,
    profile,
    with_options,
)

from testkit import run_virtual

NO_LOSS = LossConfig()


def lossless(name: str, **changes: Any) -> LinkProfile:
    return dataclasses.replace(profile(name), loss=NO_LOSS, **changes)


def test_ideal_send_and_receive_are_synchronous() -> None:
    ideal = profile("ideal")
    stats = LinkStats()
    tx = TxShaper(ideal, Medium(ideal), node_id=1, stats=stats)
    puts: list[tuple[bytes, bytes | None]] = []
    coro = tx.send(b"hello", lambda payload, att: puts.append((payload, att)))
    # One step of the coroutine, no event loop: it must finish without yielding.
    with pytest.raises(StopIteration) as done:
        coro.send(None)
    assert done.value.value is True
    assert puts == [(b"hello", None)]
    assert (stats.frames_sent, stats.fragments_sent, stats.bytes_sent) == (1, 1, 5)
    rx = RxShaper(ideal, node_id=2, stats=stats)
    got: list[bytes] = []
    rx.receive(keys.robot_key("s", "quantum", 1), b"hello", None, got.append)
    assert got == [b"hello"]
    assert (stats.frames_received, stats.frames_delivered) == (1, 1)


def test_a_node_sends_one_frame_at_a_time_in_fifo_order() -> None:
    zigbee = lossless("zigbee")

    async def main() -> list[tuple[float, bytes]]:
        loop = asyncio.get_running_loop()
        tx = TxShaper(zigbee, Medium(zigbee), node_id=1, stats=LinkStats())
        puts: list[tuple[float, bytes]] = []
        frames = [bytes([i]) * 50 for i in range(8)]
        results = await asyncio.gather(
            *(tx.send(f, lambda p, a: puts.append((loop.time(), p))) for f in frames)
        )
        assert all(results)
        return puts

    puts = run_virtual(main())
    assert [p for _, p in puts] == [bytes([i]) * 50 for i in range(8)]
    exchange = zigbee.airtime(50) + zigbee.medium.ack_s
    # each frame needs at least CCA + turnaround + airtime + ACK after the previous one
    min_gap = zigbee.medium.cca_s + zigbee.medium.turnaround_s + exchange
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(puts)]
    assert min(gaps) >= min_gap - 1e-12


def test_frames_beyond_the_queue_are_dropped_as_queue_full() -> None:
    zigbee = lossless("zigbee")

    async def main() -> tuple[list[bool], LinkStats]:
        stats = LinkStats()
        tx = TxShaper(zigbee, Medium(zigbee), node_id=1, stats=stats, max_queue=2)
        results = await asyncio.gather(*(tx.send(b"x" * 20, lambda p, a: None)
                                         for _ in range(10)))
        return list(results), stats

    results, stats = run_virtual(main())
    # one on air and two waiting; the other seven are refused at once
    assert results == [True, True, True] + [False] * 7
    assert stats.drops["queue_full"] == 7
    assert stats.frames_sent == 3


def test_duty_cycle_off_time_follows_every_frame() -> None:
    lora = lossless("lora", duty_cycle_max_wait_s=1e6)
    air = lora.airtime(24)

    async def main() -> list[float]:
        loop = asyncio.get_running_loop()
        tx = TxShaper(lora, Medium(lora), node_id=1, stats=LinkStats())
        ends: list[float] = []
        await asyncio.gather(*(tx.send(b"y" * 24, lambda p, a: ends.append(loop.time()))
                               for _ in range(5)))
        return ends

    ends = run_virtual(main())
    assert ends[0] == pytest.approx(air)
    # a frame ends at start + T; the next may start only T (1/DC - 1) after that end
    for a, b in itertools.pairwise(ends):
        assert (b - air) - a == pytest.approx(air * (1 / 0.01 - 1), rel=1e-9)


def test_a_frame_that_would_wait_too_long_for_the_duty_cycle_is_dropped() -> None:
    lora = lossless("lora")
    period = lora.airtime(24) / 0.01
    # frame i would wait i * T / DC; the limit is 60 s
    expected_sent = int(lora.duty_cycle_max_wait_s // period) + 1

    async def main() -> LinkStats:
        stats = LinkStats()
        tx = TxShaper(lora, Medium(lora), node_id=1, stats=stats)
        await asyncio.gather(*(tx.send(b"z" * 24, lambda p, a: None) for _ in range(12)))
        return stats

    stats = run_virtual(main())
    assert stats.frames_sent == expected_sent == 8
    assert stats.drops["duty_cycle"] == 12 - expected_sent


def fragment_run(drop_index: int | None) -> tuple[list[tuple[bytes, bytes | None]], list[bytes],
                                                   LinkStats, list[float]]:
    zigbee = lossless("zigbee")
    mtu = zigbee.max_payload_bytes
    assert mtu is not None
    frame = bytes(range(256)) * 2
    frame = frame[: 2 * mtu + 1]

    async def main() -> tuple[list[tuple[bytes, bytes | None]], list[bytes], LinkStats,
                              list[float]]:
        loop = asyncio.get_running_loop()
        rx_stats = LinkStats()
        rx = RxShaper(zigbee, node_id=2, stats=rx_stats)
        tx = TxShaper(zigbee, Medium(zigbee), node_id=1, stats=LinkStats())
        puts: list[tuple[bytes, bytes | None]] = []
        got: list[bytes] = []
        marks: list[float] = []

        def put(payload: bytes, att: bytes | None) -> None:
            puts.append((payload, att))
            if len(puts) - 1 != drop_index:
                rx.receive(keys.robot_key("s", "quantum", 1), payload, att, got.append)

        assert await tx.send(frame, put)
        marks.append(loop.time())
        timeout = zigbee.reassembly_timeout()
        await asyncio.sleep(0.9 * timeout)
        marks.append(rx_stats.drops["reassembly_timeout"])
        await asyncio.sleep(0.2 * timeout)
        marks.append(rx_stats.drops["reassembly_timeout"])
        return puts, got, rx_stats, marks

    return run_virtual(main())


def test_k_mtu_plus_one_bytes_go_as_k_plus_one_fragments_and_reassemble() -> None:
    puts, got, stats, _ = fragment_run(None)
    frame = (bytes(range(256)) * 2)[: 2 * 84 + 1]
    assert [len(p) for p, _ in puts] == [84, 84, 1]
    assert all(att is not None and len(att) == FRAGMENT_HEADER_BYTES for _, att in puts)
    assert got == [frame]
    assert stats.drops["reassembly_timeout"] == 0


def test_a_lost_fragment_loses_the_message_after_the_timeout() -> None:
    puts, got, stats, marks = fragment_run(1)
    assert len(puts) == 3
    assert got == []
    # not before the timeout (counted from the last fragment), and once after it
    assert marks[1:] == [0, 1]
    assert stats.drops["reassembly_timeout"] == 1


def test_receive_rejects_an_attachment_that_is_no_fragment_header() -> None:
    rx = RxShaper(lossless("zigbee"), node_id=2, stats=LinkStats())
    with pytest.raises(ProtocolError) as info:
        rx.receive("k", b"x", b"not-a-header", lambda f: None)
    assert info.value.field == "attachment"


def test_time_scale_divides_the_real_waits() -> None:
    # 50 B at 1 kb/s: 0.4 s modelled airtime; 2 s modelled latency; x20 faster.
    scale = 20.0
    link = LinkProfile(name="slow", bitrate_bps=1000.0, time_scale=scale,
                       latency=LatencyConfig(kind="constant", value_s=2.0))
    airtime = link.airtime(50)

    async def main() -> tuple[float, float]:
        loop = asyncio.get_running_loop()
        tx = TxShaper(link, Medium(link), node_id=1, stats=LinkStats())
        rx = RxShaper(link, node_id=2, stats=LinkStats())
        done = asyncio.Event()
        t0 = loop.time()
        assert await tx.send(b"a" * 50, lambda p, a: None)
        tx_wait = loop.time() - t0
        t1 = loop.time()
        stamp: list[float] = []

        def deliver(frame: bytes) -> None:
            stamp.append(loop.time())
            done.set()

        rx.receive("k", b"a" * 50, None, deliver)
        await asyncio.wait_for(done.wait(), timeout=10)
        return tx_wait, stamp[0] - t1

    tx_wait, rx_wait = asyncio.run(main())
    # never early; generous bound on lateness (a loaded 2-core machine)
    assert airtime / scale - 1e-3 <= tx_wait <= airtime / scale + 0.25
    assert 2.0 / scale - 1e-3 <= rx_wait <= 2.0 / scale + 0.25


def test_time_scale_applies_to_sampled_latencies_on_a_real_loop() -> None:
    scale = 100.0
    wifi = with_options(lossless("wifi"), time_scale=scale, seed=3)

    async def main() -> tuple[list[float], list[float]]:
        loop = asyncio.get_running_loop()
        stats = LinkStats(keep_samples=50)
        rx = RxShaper(wifi, node_id=2, stats=stats)
        arrived: dict[int, float] = {}
        all_done = asyncio.Event()
        t0 = loop.time()
        for i in range(20):
            def deliver(frame: bytes) -> None:
                arrived[frame[0]] = loop.time() - t0
                if len(arrived) == 20:
                    all_done.set()
            rx.receive("k", bytes([i]), None, deliver)
        await asyncio.wait_for(all_done.wait(), timeout=20)
        return [arrived[i] for i in range(20)], stats.rx_delay.samples

    real, modelled = asyncio.run(main())
    for r, m in zip(real, modelled, strict=True):
        assert m / scale - 1e-3 <= r <= m / scale + 0.25


def test_close_abandons_the_frame_on_air_and_refuses_new_ones() -> None:
    lora = lossless("lora-sf12")

    async def main() -> tuple[bool, list[bytes], float]:
        loop = asyncio.get_running_loop()
        tx = TxShaper(lora, Medium(lora), node_id=1, stats=LinkStats())
        puts: list[bytes] = []
        task = asyncio.create_task(tx.send(b"q" * 20, lambda p, a: puts.append(p)))
        await asyncio.sleep(0.1)
        tx.close()
        result = await task
        with pytest.raises(LinkError):
            await tx.send(b"r", lambda p, a: None)
        return result, puts, loop.time()

    result, puts, when = run_virtual(main())
    assert result is False and puts == []
    assert when < 1.0  # it did not sit out the 1.3 s airtime


def test_close_cancels_pending_deliveries() -> None:
    wifi = lossless("wifi")

    async def main() -> list[bytes]:
        rx = RxShaper(wifi, node_id=2, stats=LinkStats())
        got: list[bytes] = []
        for i in range(50):
            rx.receive("k", bytes([i]), None, got.append)
        rx.close()
        rx.receive("k", b"late", None, got.append)
        await asyncio.sleep(100.0)
        return got

    assert run_virtual(main()) == []


def test_a_medium_of_another_time_scale_is_refused() -> None:
    wifi = profile("wifi")
    with pytest.raises(LinkError):
        TxShaper(with_options(wifi, time_scale=10), Medium(wifi), node_id=1, stats=LinkStats())


def tx_delays(order: list[int], seed: int) -> dict[int, list[float]]:
    wifi = with_options(lossless("wifi"), seed=seed)

    async def main() -> dict[int, list[float]]:
        medium = Medium(wifi)
        shapers = {n: TxShaper(wifi, medium, node_id=n, stats=LinkStats(keep_samples=100))
                   for n in order}
        for _ in range(30):
            # all three at the same instant: one goes at once, the others back off
            await asyncio.gather(*(shapers[n].send(b"m" * 100, lambda p, a: None)
                                   for n in sorted(shapers)))
            await asyncio.sleep(0.01)
        return {n: s.stats.tx_delay.samples for n, s in shapers.items()}

    return run_virtual(main())


def test_runs_are_reproducible_whatever_order_nodes_are_created_in() -> None:
    a = tx_delays([1, 2, 3], seed=11)
    b = tx_delays([3, 1, 2], seed=11)
    assert a == b
    assert tx_delays([1, 2, 3], seed=12) != a


def test_rx_counts_received_delivered_and_lost() -> None:
    link = LinkProfile(name="lossy", loss=LossConfig(kind="bernoulli", p=0.5), seed=5)
    stats = LinkStats()
    rx = RxShaper(link, node_id=2, stats=stats)
    got: list[bytes] = []
    for i in range(1000):
        rx.receive("k", bytes([i % 256]), None, got.append)  # no delay: delivered at once
    assert stats.frames_received == 1000
    assert stats.frames_delivered == len(got) == 1000 - stats.drops["loss"]
    assert 0 < stats.drops["loss"] < 1000


def test_a_fragments_auth_block_is_charged_airtime_as_its_payload_is() -> None:
    lora = profile("lora-sf7")

    def airtime(extra: int) -> float:
        async def main() -> float:
            stats = LinkStats()
            tx = TxShaper(lora, Medium(lora), node_id=1, stats=stats)
            assert await tx.send(b"r" * 60, lambda p, a: None, extra_bytes=extra)
            return stats.airtime_s
        return run_virtual(main())

    assert airtime(0) == pytest.approx(lora.airtime(60))
    assert airtime(11) == pytest.approx(lora.airtime(71))  # a 4-byte MAC's block
    assert lora.airtime(71) > lora.airtime(60)


def test_a_secure_sender_cuts_at_the_mtu_less_the_auth_block_so_what_is_on_air_fits() -> None:
    zigbee = lossless("zigbee")  # 84-byte frames
    frame = bytes(range(200))

    async def main(extra: int) -> tuple[list[tuple[bytes, bytes | None]], list[bytes],
                                        LinkStats]:
        rx = RxShaper(zigbee, node_id=2, stats=LinkStats(), reserve=71)
        stats = LinkStats()
        tx = TxShaper(zigbee, Medium(zigbee), node_id=1, stats=stats)
        puts: list[tuple[bytes, bytes | None]] = []
        got: list[bytes] = []

        def put(payload: bytes, att: bytes | None) -> None:
            puts.append((payload, att))
            rx.receive(keys.robot_key("s", "localization", 1), payload, att, got.append)

        assert await tx.send(frame, put, extra_bytes=extra)
        await asyncio.sleep(1.0)
        return puts, got, stats

    for extra, sizes in ((71, [13] * 15 + [5]), (11, [73, 73, 54]), (0, [84, 84, 32])):
        puts, got, stats = run_virtual(main(extra))
        assert [len(p) for p, _ in puts] == sizes
        assert max(len(p) for p, _ in puts) + extra <= 84
        assert got == [frame]
        assert stats.bytes_sent == 200 + extra * len(sizes)
        assert stats.airtime_s == pytest.approx(sum(zigbee.airtime(n + extra) for n in sizes))


def test_an_auth_block_that_leaves_no_room_in_a_fragment_is_refused() -> None:
    from qswarm_net.links import Fragmenter, check_fragment, fragment_room

    assert fragment_room(None, 71) is None
    assert fragment_room(84, 71) == 13
    with pytest.raises(LinkError, match="max_payload_bytes 51"):
        Fragmenter(51).pieces(bytes(100), 71)
    assert [len(p) for p, _ in Fragmenter(51).pieces(bytes(100))] == [51, 49]
    # a receiver that knows senders keep 71 bytes back takes the count of 13-byte pieces
    # that a frame of the limit has, and still refuses one more than that
    limit = 13 * 100
    check_fragment(0, 100, bytes(13), mtu=84, limit=limit, reserve=71)
    with pytest.raises(ProtocolError):
        check_fragment(0, 100, bytes(13), mtu=84, limit=limit)
    with pytest.raises(ProtocolError):
        check_fragment(0, 101, bytes(13), mtu=84, limit=limit, reserve=71)
