"""The shared channel's model and clock, without a network: HorizonClockLoop runs timers
exactly and never ahead of its horizon; ChannelModel decides a set of frames the same
whatever order they reach it in, and the same as TxShapers sharing one Medium; the job and
grant wire format refuses malformed batches."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest

from protocol import ProtocolError
from qswarm_net.links import (
    ChannelModel,
    HorizonClockLoop,
    LinkStats,
    Medium,
    TxShaper,
    VirtualClockLoop,
    profile,
    with_options,
)
from qswarm_net.transport import (
    ChannelInfo,
    decode_grant_batch,
    decode_grants,
    decode_job_batch,
    decode_jobs,
    encode_grants,
    encode_jobs,
)


def test_horizon_loop_runs_timers_on_time_in_order_and_behind_the_horizon() -> None:
    lag = 0.01
    origin = time.monotonic()
    loop = HorizonClockLoop(origin, lag)
    rng = np.random.default_rng(5)
    due = sorted(float(t) for t in rng.uniform(0.0, 0.05, 40))
    seen: list[tuple[float, float, float]] = []

    async def main() -> None:
        done = loop.create_future()
        for t in rng.permutation(due):
            loop.call_at(float(t), lambda t=float(t): seen.append(
                (t, loop.time(), time.monotonic() - origin - lag)))
        loop.call_at(0.06, done.set_result, None)
        await done

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    assert [s[0] for s in seen] == due                   # in due order
    assert all(abs(s[1] - s[0]) < 1e-12 for s in seen)  # on time (to rounding)
    assert all(s[2] >= s[0] for s in seen)              # never before the horizon got there


def _frames(n_nodes: int, seed: int, *, rate: float, duration: float, size: int):
    rng = np.random.default_rng(seed)
    frames = []
    for node in range(1, n_nodes + 1):
        t = float(rng.exponential(1 / rate))
        while t < duration:
            frames.append((node, t, [size]))
            t += float(rng.exponential(1 / rate))
    return frames


def _run_model(link, frames, order) -> dict:
    """Every frame submitted to one ChannelModel before its time, in `order`."""
    loop = VirtualClockLoop()
    out: dict = {}

    async def main() -> None:
        model = ChannelModel(link)
        pending = len(frames)
        done = loop.create_future()

        def finish(i, cause, airtime):
            nonlocal pending
            out.setdefault(i, {})["cause"] = cause
            pending -= 1
            if pending == 0:
                done.set_result(None)

        for i in order:
            node, t, sizes = frames[i]
            model.submit(node, t, sizes,
                         lambda index, end, i=i: out.setdefault(i, {}).setdefault("ends", [])
                         .append(end),
                         lambda cause, air, i=i: finish(i, cause, air))
        await done
        out["late"] = model.late
        out["collisions"] = model.medium.stats.collisions
        await model.close()

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    return out


def _run_shapers(link, frames) -> dict:
    """The same frames through TxShapers sharing one Medium, each sent at its time."""
    loop = VirtualClockLoop()
    out: dict = {}

    async def main() -> None:
        medium = Medium(link, seed=link.seed)
        medium.epoch = 0.0
        shapers = {node: TxShaper(link, medium, node_id=node, stats=LinkStats())
                   for node in {f[0] for f in frames}}
        tasks = []

        def start(i):
            node, _, sizes = frames[i]
            ends: list[float] = []
            out[i] = {"ends": ends}

            async def go():
                ok = await shapers[node].send(bytes(sizes[0]), lambda p, a: ends.append(
                    link.real_to_modelled(loop.time())))
                out[i]["ok"] = ok
            tasks.append(asyncio.ensure_future(go()))

        for i, (_, t, _) in enumerate(frames):
            loop.call_at(link.modelled_to_real(t), start, i)
        await asyncio.sleep(link.modelled_to_real(max(f[1] for f in frames)) + 1e-9)
        await asyncio.gather(*tasks)
        out["collisions"] = medium.stats.collisions

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    return out


@pytest.mark.parametrize("name, rate", [("lora-sf7", 0.5), ("zigbee", 30.0)])
def test_model_decides_the_same_whatever_order_frames_reach_it(name: str, rate: float) -> None:
    # (802.11 DCF is left out: its backoffs end on a slot grid shared by every sender, so
    # events at one instant are common there, and they run in the order they were
    # scheduled; docs/links.md, "One channel across processes")
    link = with_options(profile(name), time_scale=1.0, seed=3)
    frames = _frames(12, 7, rate=rate, duration=40 / rate, size=30)
    forward = _run_model(link, frames, range(len(frames)))
    shuffled = _run_model(link, frames, np.random.default_rng(1).permutation(len(frames)))
    assert forward["late"] == shuffled["late"] == 0
    assert forward == shuffled
    assert forward["collisions"] > 0   # the load contends: the comparison has teeth


@pytest.mark.parametrize("name, rate", [("lora-sf7", 0.5), ("zigbee", 30.0)])
def test_model_matches_shapers_sharing_one_medium(name: str, rate: float) -> None:
    link = with_options(profile(name), time_scale=1.0, seed=4)
    frames = _frames(10, 11, rate=rate, duration=40 / rate, size=30)
    model = _run_model(link, frames, range(len(frames)))
    shapers = _run_shapers(link, frames)
    for i in range(len(frames)):
        assert (model[i]["cause"] is None) == shapers[i]["ok"], i
        if shapers[i]["ok"]:
            assert model[i]["ends"] == pytest.approx(shapers[i]["ends"], abs=1e-9), i
    assert model["collisions"] == shapers["collisions"] > 0


def test_a_frame_that_comes_after_its_time_is_counted_late_and_still_carried() -> None:
    link = with_options(profile("lora-sf7"), time_scale=1.0, seed=0)
    loop = VirtualClockLoop()
    result: dict = {}

    async def main() -> None:
        model = ChannelModel(link)
        await asyncio.sleep(1.0)                 # the model's clock is at 1 s
        done = loop.create_future()
        model.submit(5, 0.5, [20], lambda i, end: result.setdefault("end", end),
                     lambda cause, air: done.set_result((cause, air)))
        result["done"] = await done
        result["late"] = model.late
        await model.close()

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    assert result["late"] == 1
    assert result["done"] == (None, pytest.approx(link.airtime(20)))
    assert result["end"] == pytest.approx(0.5 + link.airtime(20))   # from its arrival time


def test_wire_round_trip() -> None:
    jobs = [(3, 0, 1.25, [40]), (2**32 - 1, 2**32 - 1, 0.0, [84, 84, 5])]
    assert [tuple(j) for j in decode_jobs(encode_jobs(jobs), mtu=84)] == jobs
    on_air, done = [(3, 0, 0, 1.5)], [(3, 0, None, 0.04), (4, 9, "collision", 0.1)]
    got = decode_grants(encode_grants(on_air, done))
    assert [tuple(g) for g in got[0]] == on_air and [tuple(d) for d in got[1]] == done
    info = ChannelInfo("lora-sf7", 20.0, 3, 1_700_000_000_000_000_000, 0.02, lockstep=True)
    assert ChannelInfo.decode(info.encode()) == info


def test_wire_carries_the_lockstep_clock_and_still_reads_version_1() -> None:
    import msgpack

    clock = (7, 1.5, 12, 30, False)
    assert decode_job_batch(encode_jobs([(3, 0, 1.25, [40])], clock), mtu=84)[1] == clock
    assert decode_job_batch(encode_jobs([], (7, None, 1, 0, True)), mtu=84) == (
        [], (7, None, 1, 0, True))
    assert decode_job_batch(msgpack.packb([1, [[3, 0, 1.25, [40]]]]), mtu=84)[1] is None
    assert decode_grant_batch(encode_grants([], [], (8, 2.0)))[2] == (8, 2.0)
    assert decode_grant_batch(msgpack.packb([1, [[3, 0, 0, 1.5]], []]))[2] is None


@pytest.mark.parametrize("batch", [
    [2, [], [1, 1.0, 1, 1]], [2, [], [1, -1.0, 1, 1, False]], [2, [], [-1, 1.0, 1, 1, False]],
    [2, [], [1, 1.0, 1, 1, 0]], [2, [], [1, math.inf, 1, 1, False]], [1, [], None],
])
def test_malformed_clock_reports_are_refused(batch) -> None:
    import msgpack

    with pytest.raises(ProtocolError):
        decode_job_batch(msgpack.packb(batch), mtu=84)


@pytest.mark.parametrize("tick", [[1], [1, -1.0], [-1, 1.0], [1, math.nan], "x"])
def test_malformed_ticks_are_refused(tick) -> None:
    import msgpack

    with pytest.raises(ProtocolError):
        decode_grant_batch(msgpack.packb([2, [], [], tick]))


def test_a_permit_holds_the_clock_and_the_idle_hook_hears_the_next_timer() -> None:
    origin = time.monotonic()
    loop = HorizonClockLoop(origin, 0.0)
    heard: list[float] = []
    ran: list[float] = []

    def on_idle(next_due: float) -> None:
        heard.append(next_due)
        if len(heard) == 3:  # held for a while: let it go on to the timer
            loop.permit = math.inf

    async def main() -> None:
        start = loop.time()
        loop.permit = start + 0.001
        loop.idle_hook = on_idle
        loop.call_at(start + 0.002, lambda: ran.append(loop.time()))
        await asyncio.sleep(0.003)
        return start

    try:
        start = loop.run_until_complete(main())
    finally:
        loop.close()
    assert heard[0] == pytest.approx(start + 0.002)  # its next timer, told before it waits
    assert len(heard) >= 3 and ran == [pytest.approx(start + 0.002, abs=1e-12)]


@pytest.mark.parametrize("batch", [
    b"\xc1", [2, []], [1], [1, [[1, 0, 1.0]]], [1, [[1, 0, 1.0, []]]],
    [1, [[1, 0, 1.0, [0]]]], [1, [[1, 0, 1.0, [85]]]], [1, [[-1, 0, 1.0, [5]]]],
    [1, [[1, 0, math.nan, [5]]]], [1, [[1, 0, -1.0, [5]]]], [1, [[1, 0, 1, [5]]]],
    [1, [[1, 0, 1.0, [5] * 65_536]]], [1, [[1, 0, 1.0, [5.0]]]],
])
def test_malformed_job_batches_are_refused(batch) -> None:
    import msgpack

    payload = batch if isinstance(batch, bytes) else msgpack.packb(batch)
    with pytest.raises(ProtocolError):
        decode_jobs(payload, mtu=84)


@pytest.mark.parametrize("batch", [
    [1, []], [1, [[1, 0, 0, 1.0]], [[1, 0, "melted", 0.0]]], [1, [[1, 0, -1, 1.0]], []],
    [1, [], [[1, 0, None, math.inf]]], [0, [], []],
])
def test_malformed_grant_batches_are_refused(batch) -> None:
    import msgpack

    with pytest.raises(ProtocolError):
        decode_grants(msgpack.packb(batch))
