"""Transport latency and throughput over the `ideal` link against raw zenoh-python.

Run by hand: `python bench/bench_transport.py [--samples N] [--messages N] [--repeats N]`.

Two sessions in one process, one listening on loopback, the other connected to it as a
client. Every repeat measures, one after the other so that all see the same host load:
- raw: zenoh-python `put` on one session -> a callback on the other (the floor);
- handover: raw callbacks that hand every sample to an asyncio loop with
  `call_soon_threadsafe` and do nothing else (the floor of any per-sample bridge);
- ours: `Bus.send(msg)` -> codec -> Zenoh -> intake -> decode, stale check, counters ->
  handler, in the variants the transport offers (see docs/performance.md).
Latency is a z_ping-style round trip (warm-up, then N samples; percentiles in
microseconds): the pong side answers every ping, the ping side waits for the answer on the
event loop. Throughput is one-way messages per second of a burst, with congestion control
BLOCK on both sides (DROP loses messages in a burst). Ratios are ours / raw per repeat;
the summary gives their median over the repeats.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import threading
import time
from collections.abc import Callable
from contextlib import AsyncExitStack
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from protocol import Family, PositionUpdate, TaskClaim, keys
from qswarm_net.transport import SessionConfig, open_session, run

PAYLOAD = 100  # bytes, as in the raw figures in the spec

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # for testkit


def _zconf(mode: str, listen: str | None = None, connect: str | None = None) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", f'"{mode}"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("transport/shared_memory/enabled", "false")
    if listen:
        conf.insert_json5("listen/endpoints", f'["{listen}"]')
    if connect:
        conf.insert_json5("connect/endpoints", f'["{connect}"]')
    return conf


def _pair(endpoint: str) -> tuple[zenoh.Session, zenoh.Session]:
    return zenoh.open(_zconf("peer", listen=endpoint)), zenoh.open(_zconf("client", connect=endpoint))


# -- round trips: every variant is open at once, and they take turns in short blocks ----------


def _timed_on_thread(n: int, ping: Callable[[], None], got: threading.Event) -> list[float]:
    """n round trips in microseconds, waiting on a threading.Event (blocks the loop)."""
    out = []
    for _ in range(n):
        got.clear()
        t0 = time.perf_counter_ns()
        ping()
        if not got.wait(2.0):
            raise RuntimeError("ping lost")
        out.append((time.perf_counter_ns() - t0) / 1e3)
    return out


async def _timed_on_loop(n: int, ping: Callable[[], None], got: asyncio.Event) -> list[float]:
    """n round trips in microseconds, waiting on the event loop."""
    out = []
    async with asyncio.timeout(10):
        for _ in range(n):
            got.clear()
            t0 = time.perf_counter_ns()
            ping()
            await got.wait()
            out.append((time.perf_counter_ns() - t0) / 1e3)
    return out


class RawPingPong:
    """zenoh-python alone: the pong callback answers on Zenoh's thread, the ping side waits
    on a threading.Event."""

    def __init__(self, endpoint: str) -> None:
        self.a, self.b = _pair(endpoint)
        block = zenoh.CongestionControl.BLOCK
        self.ping_pub = self.a.declare_publisher("bench/ping", congestion_control=block,
                                                 express=True)
        self.pong_pub = self.b.declare_publisher("bench/pong", congestion_control=block,
                                                 express=True)
        self.got: Any = threading.Event()
        self.b.declare_subscriber("bench/ping", zenoh.handlers.Callback(
            self.answer, indirect=False))
        self.a.declare_subscriber("bench/pong", zenoh.handlers.Callback(
            self.on_pong, indirect=False))

    def answer(self, sample: zenoh.Sample) -> None:
        self.pong_pub.put(sample.payload.to_bytes())

    def on_pong(self, sample: zenoh.Sample) -> None:
        self.got.set()

    async def block(self, n: int) -> list[float]:
        payload = bytes(PAYLOAD)
        return _timed_on_thread(n, lambda: self.ping_pub.put(payload), self.got)

    async def aclose(self) -> None:
        self.b.close()
        self.a.close()


class HandoverPingPong(RawPingPong):
    """Raw callbacks that hand every sample to the loop with call_soon_threadsafe: the loop
    answers the ping and receives the pong. The floor of any per-sample bridge. With
    `one_hop`, the pong is answered on Zenoh's thread and only the ping side waits on the
    loop (the floor of a round trip whose far end needs no loop)."""

    def __init__(self, endpoint: str, *, one_hop: bool = False) -> None:
        self.loop = asyncio.get_running_loop()
        self.one_hop = one_hop
        super().__init__(endpoint)
        self.got = asyncio.Event()

    def answer(self, sample: zenoh.Sample) -> None:
        if self.one_hop:
            self.pong_pub.put(sample.payload.to_bytes())
        else:
            self.loop.call_soon_threadsafe(self.pong_pub.put, sample.payload.to_bytes())

    def on_pong(self, sample: zenoh.Sample) -> None:
        self.loop.call_soon_threadsafe(self.got.set)

    async def block(self, n: int) -> list[float]:
        payload = bytes(PAYLOAD)
        return await _timed_on_loop(n, lambda: self.ping_pub.put(payload), self.got)


class OurPingPong:
    """Two buses on two sessions; the ping side waits on the loop. With `pong_off_loop`
    the pong handler is declared thread-safe and answers on Zenoh's thread. With
    `ping_off_loop` too, the ping side's handler is thread-safe as well and the ping waits
    on a threading.Event, as the raw one does: no event loop anywhere in the round trip."""

    def __init__(self, endpoint: str, swarm: str, *, pong_off_loop: bool,
                 ping_off_loop: bool = False) -> None:
        self.endpoint, self.swarm = endpoint, swarm
        self.pong_off_loop, self.ping_off_loop = pong_off_loop, ping_off_loop
        self.stack = AsyncExitStack()

    async def open(self) -> OurPingPong:
        swarm, endpoint = self.swarm, self.endpoint
        sa = await self.stack.enter_async_context(
            open_session(SessionConfig(swarm=swarm, listen=(endpoint,))))
        sb = await self.stack.enter_async_context(
            open_session(SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))))
        self.ping = sa.open_bus(1)
        pong = sb.open_bus(2)
        self.got = asyncio.Event()
        self.got_thread = threading.Event()
        pong.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, 1),
                       lambda env, key: pong.send(env.message), threadsafe=self.pong_off_loop)
        ping_got = self.got_thread if self.ping_off_loop else self.got
        self.ping.subscribe(keys.robot_key(swarm, Family.LOCALIZATION, 2),
                            lambda env, key: ping_got.set(), threadsafe=self.ping_off_loop)
        return self

    async def block(self, n: int) -> list[float]:
        msg = PositionUpdate(x=1.0, y=2.0, heading=0.1)
        if self.ping_off_loop:  # blocks the loop, as the raw ping does
            return _timed_on_thread(n, lambda: self.ping.send(msg), self.got_thread)
        return await _timed_on_loop(n, lambda: self.ping.send(msg), self.got)

    async def aclose(self) -> None:
        await self.stack.aclose()


async def round_trips(samples: int, warmup: int, block: int) -> dict[str, np.ndarray]:
    """Round trips of every variant, taking turns `block` pings at a time."""
    variants: dict[str, Any] = {}
    try:
        variants["raw"] = RawPingPong(_endpoint())
        variants["handover floor, 2 hops"] = HandoverPingPong(_endpoint())
        variants["handover floor, 1 hop"] = HandoverPingPong(_endpoint(), one_hop=True)
        variants["ours, both on the loop"] = await OurPingPong(
            _endpoint(), "benchloop", pong_off_loop=False).open()
        variants["ours, pong off the loop"] = await OurPingPong(
            _endpoint(), "benchoff", pong_off_loop=True).open()
        variants["ours, both off the loop"] = await OurPingPong(
            _endpoint(), "benchnoloop", pong_off_loop=True, ping_off_loop=True).open()
        await asyncio.sleep(0.5)  # let the declarations propagate (a benchmark, not a test)
        for variant in variants.values():
            await variant.block(warmup)
        out: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(max(1, samples // block)):
            for name, variant in variants.items():
                out[name] += await variant.block(block)
        return {name: np.array(values) for name, values in out.items()}
    finally:
        for variant in variants.values():
            await variant.aclose()


# -- throughput, one after the other ----------------------------------------------------------


def raw_throughput(endpoint: str, messages: int) -> float:
    a, b = _pair(endpoint)
    pub = a.declare_publisher("bench/tp", congestion_control=zenoh.CongestionControl.BLOCK)
    count = [0]
    done = threading.Event()

    def on_sample(sample):
        sample.payload.to_bytes()
        count[0] += 1
        if count[0] == messages:
            done.set()

    b.declare_subscriber("bench/tp", zenoh.handlers.Callback(on_sample, indirect=False))
    time.sleep(0.5)
    payload = bytes(PAYLOAD)
    t0 = time.perf_counter()
    for _ in range(messages):
        pub.put(payload)
    done.wait(60)
    dt = time.perf_counter() - t0
    b.close()
    a.close()
    if count[0] != messages:
        raise RuntimeError(f"raw throughput lost {messages - count[0]} of {messages}")
    return messages / dt


async def handover_throughput(endpoint: str, messages: int) -> float:
    """Raw callbacks, each sample handed to the loop with its own call_soon_threadsafe."""
    a, b = _pair(endpoint)
    loop = asyncio.get_running_loop()
    pub = a.declare_publisher("bench/tp", congestion_control=zenoh.CongestionControl.BLOCK)
    count = [0]
    done = asyncio.Event()

    def on_loop(payload: bytes) -> None:
        count[0] += 1
        if count[0] == messages:
            done.set()

    b.declare_subscriber("bench/tp", zenoh.handlers.Callback(
        lambda s: loop.call_soon_threadsafe(on_loop, s.payload.to_bytes()), indirect=False))
    await asyncio.sleep(0.5)
    payload = bytes(PAYLOAD)
    t0 = time.perf_counter()
    try:
        for i in range(messages):
            pub.put(payload)
            if i % 512 == 0:
                await asyncio.sleep(0)
        await asyncio.wait_for(done.wait(), 60)
    finally:
        b.close()
        a.close()
    return messages / (time.perf_counter() - t0)


async def ours_throughput(endpoint: str, messages: int, **subscribe_options) -> tuple[float, int]:
    """A burst of TaskClaims (a BLOCK family, as the raw floor uses) to one subscription."""
    swarm = "benchtp"
    async with open_session(SessionConfig(swarm=swarm, listen=(endpoint,))) as sa, \
            open_session(SessionConfig(swarm=swarm, mode="client", connect=(endpoint,),
                                       queue_capacity=messages)) as sb:
        sender = sa.open_bus(1)
        receiver = sb.open_bus(2)
        done = asyncio.Event()
        count = [0]
        loop = asyncio.get_running_loop()
        off_loop = subscribe_options.get("threadsafe", False)

        def on_msg(env, key):
            count[0] += 1
            if count[0] == messages:
                if off_loop:
                    loop.call_soon_threadsafe(done.set)
                else:
                    done.set()

        receiver.subscribe(keys.family_pattern(swarm, Family.TASK), on_msg, **subscribe_options)
        await asyncio.sleep(0.5)
        msg = TaskClaim(task_id=1, cost=2.5)
        t0 = time.perf_counter()
        send = sender.send
        for i in range(messages):
            send(msg)
            if i % 512 == 0:
                await asyncio.sleep(0)  # let the receiving side drain
        try:
            await asyncio.wait_for(done.wait(), 60)
        except TimeoutError:
            pass
        dt = time.perf_counter() - t0
        return messages / dt, messages - count[0]


THROUGHPUTS: dict[str, Callable] = {
    "handover floor": lambda ep, n: (run(handover_throughput(ep, n)), 0),
    "ours, callback intake": lambda ep, n: run(ours_throughput(ep, n)),
    "ours, batched intake": lambda ep, n: run(ours_throughput(ep, n, batched=True)),
    "ours, handler off the loop": lambda ep, n: run(ours_throughput(ep, n, threadsafe=True)),
}


def _endpoint() -> str:
    from testkit import free_port

    return f"tcp/127.0.0.1:{free_port()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="round trips per variant")
    parser.add_argument("--block", type=int, default=50,
                        help="round trips a variant makes before the next one takes its turn")
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--messages", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=5,
                        help="measure everything this many times; report the medians")
    args = parser.parse_args()

    def pct(a: np.ndarray) -> str:
        return f"p50 {np.percentile(a, 50):7.1f} us  p99 {np.percentile(a, 99):7.1f} us"

    # Every variant sees the same host load (this machine is shared and its speed drifts):
    # round trips take turns in short blocks; throughputs run one after the other.
    rtt: dict[str, list[float]] = {}
    tp: dict[str, list[float]] = {name: [] for name in THROUGHPUTS}
    for r in range(args.repeats):
        trips = run(round_trips(args.samples, args.warmup, args.block))
        raw_p50 = np.percentile(trips["raw"], 50)
        print(f"repeat {r + 1}: round trip")
        for name, values in trips.items():
            ratio = np.percentile(values, 50) / raw_p50
            if name != "raw":
                rtt.setdefault(name, []).append(ratio)
            print(f"   {name:27s} {pct(values)}  ratio {ratio:.2f}")
        raw_tp = raw_throughput(_endpoint(), args.messages)
        print(f"          throughput raw {raw_tp:9.0f} msg/s")
        for name, measure in THROUGHPUTS.items():
            ours_tp, lost = measure(_endpoint(), args.messages)
            tp[name].append(ours_tp / raw_tp)
            print(f"   {name:27s} {ours_tp:9.0f} msg/s  ratio {tp[name][-1]:.2f}"
                  + (f"  (lost {lost})" if lost else ""))
    def summary(values: list[float]) -> str:
        runs = ", ".join(f"{x:.2f}" for x in values)
        return f"median {np.median(values):.2f} (runs {runs})"

    print("\nround trip p50, ratio to raw (target <= 1.3):")
    for name, values in rtt.items():
        print(f"  {name:29s} {summary(values)}")
    print("one-way throughput, ratio to raw (target >= 0.5):")
    for name, values in tp.items():
        print(f"  {name:29s} {summary(values)}")


if __name__ == "__main__":
    main()
