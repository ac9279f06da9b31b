"""Recorder throughput with Zenoh in between, against writing MCAP directly (run by hand).

Scenarios, all measured in this run:

- floor: the same frames written with `mcap.writer.Writer.add_message`, no Zenoh, no decode;
- file: the recorder's own write path with no Zenoh (`protocol.decode` to check the frame,
  then `McapFile.write`);
- hub: many buses (default 100) on one Zenoh session publish StateReport, PositionUpdate
  and StatusUpdate as fast as the recorder keeps up, recorded from that same session (as
  `qswarm run --record` does);
- tcp: the same, recorded from a second session connected over loopback TCP (as
  `qswarm record --connect` does);
- burst: N robots (default 1 000) each publish one StateReport, PositionUpdate and
  StatusUpdate per round, a whole round at once, for several rounds, with no flow control.

hub and tcp also run with a receiver that only counts in place of the recorder: what Zenoh
and the session's bridge alone sustain here. Both keep at most `--window` frames in flight
(published, not yet written), so they measure the rate sustained with nothing dropped;
every run checks received == written and no frame dropped by the session. Prints rates and
the ratios to the floor, to the file path and to Zenoh alone.

    python bench/bench_recording.py [--messages 100000] [--buses 100] [--robots 1000]
"""

from __future__ import annotations

import argparse
import asyncio
import io
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from protocol import (
    Encoding,
    PositionUpdate,
    RobotMode,
    StateReport,
    StatusUpdate,
    decode,
    encode,
    keys,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # for testkit

STALL_S = 30.0  # a wait that sees no completion this long means frames were lost on the way


def sample_messages(rng: np.random.Generator) -> list:
    psi = np.abs(rng.normal(size=8))
    psi /= np.linalg.norm(psi)
    return [
        StateReport(3, Encoding.PLANE_S, psi, 1.5, 2.5, 0.25),
        PositionUpdate(1.5, 2.5, 0.3),
        StatusUpdate(0.8, RobotMode.ACTIVE, 0),
    ]


def floor_rate(frames: list[tuple[str, bytes]], n: int) -> float:
    """Frames/s of plain mcap add_message into memory (zstd chunks), no decode."""
    from mcap.writer import CompressionType, Writer

    writer = Writer(io.BytesIO(), chunk_size=1 << 20, compression=CompressionType.ZSTD)
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channels = {key: writer.register_channel(key, "msgpack", schema) for key, _ in frames}
    t0 = time.perf_counter()
    for i in range(n):
        key, data = frames[i % len(frames)]
        now = time.time_ns()
        writer.add_message(channels[key], now, data, now, i)
    writer.finish()
    return n / (time.perf_counter() - t0)


def file_rate(frames: list[tuple[str, bytes]], n: int, folder: Path) -> float:
    """Frames/s of the recorder's write path without Zenoh: decode, then McapFile.write."""
    from qswarm_net.recording import McapFile

    file = McapFile(folder / "file.mcap", metadata={"bench": "file"}, overwrite=True)
    t0 = time.perf_counter()
    for i in range(n):
        key, data = frames[i % len(frames)]
        env = decode(data)
        file.write(key, env.kind, time.time_ns(), env.stamp_ns, env.seq, data)
    file.finish()
    return n / (time.perf_counter() - t0)


class _Counter:
    """A session receiver that only counts (the Zenoh-only baseline), waitable like a Recorder."""

    def __init__(self) -> None:
        self.received = 0
        self._target = 0
        self._reached = asyncio.Event()

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        self.received += 1
        if self.received >= self._target:
            self._reached.set()

    async def wait_received(self, count: int, *, timeout: float) -> None:
        self._target = count
        if self.received < count:
            self._reached.clear()
            await asyncio.wait_for(self._reached.wait(), timeout)


async def zenoh_rate(mode: str, n: int, buses: int, window: int, folder: Path,
                     *, record: bool = True) -> dict:
    """Frames/s through Zenoh into the recorder (or only a counter), flow-controlled so that
    nothing is dropped."""
    from contextlib import AsyncExitStack

    from qswarm_net.recording import start_recorder
    from qswarm_net.transport import SessionConfig, open_session

    from testkit import free_port, wait_matching

    swarm = f"bench{mode}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    async with AsyncExitStack() as stack:
        hub = await stack.enter_async_context(open_session(SessionConfig(swarm=swarm, listen=(endpoint,))))
        tap = hub
        if mode == "tcp":
            tap = await stack.enter_async_context(
                open_session(SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))))
        if record:
            sink = await start_recorder(tap, folder / f"{mode}.mcap", overwrite=True,
                                        metadata={"bench": mode})
        else:
            sink = _Counter()
            tap.add_receiver(keys.swarm_pattern(swarm), sink)
        nodes = [hub.open_bus(i + 1, role=None) for i in range(buses)]
        msgs = sample_messages(np.random.default_rng(1))
        if mode == "tcp":
            await wait_matching(hub, keys.robot_key(swarm, "status", 1))
        t0 = time.perf_counter()
        sent = 0
        try:
            while sent < n:
                for _ in range(min(512, n - sent)):
                    await nodes[sent % buses].publish(msgs[sent % 3])
                    sent += 1
                if sent - sink.received > window:
                    await sink.wait_received(sent - window // 2, timeout=STALL_S)
                else:
                    await asyncio.sleep(0)
            await sink.wait_received(n, timeout=STALL_S)
        except TimeoutError:  # frames lost before the recorder (Zenoh's DROP families)
            pass
        elapsed = time.perf_counter() - t0
        if not record:
            dropped = tap.bridge_dropped
            return {"rate": sink.received / elapsed, "received": sink.received,
                    "written": sink.received, "dropped": dropped, "rejected": 0}
        await sink.aclose()
        return {"rate": sink.written / elapsed, "received": sink.received, "written": sink.written,
                "dropped": sink.bridge_dropped, "rejected": sink.rejected}


async def burst_run(robots: int, rounds: int, folder: Path) -> dict:
    """A 1 000-robot round at once (3 frames each), `rounds` times, no flow control."""
    from qswarm_net.recording import start_recorder
    from qswarm_net.transport import SessionConfig, open_session

    from testkit import free_port

    cfg = SessionConfig(swarm="benchburst", listen=(f"tcp/127.0.0.1:{free_port()}",))
    async with open_session(cfg) as hub:
        recorder = await start_recorder(hub, folder / "burst.mcap", overwrite=True)
        nodes = [hub.open_bus(i + 1, role=None) for i in range(robots)]
        msgs = sample_messages(np.random.default_rng(2))
        t0 = time.perf_counter()
        for _ in range(rounds):
            for node in nodes:
                for m in msgs:
                    await node.publish(m)
            await asyncio.sleep(0)
        total = robots * 3 * rounds
        publish_s = time.perf_counter() - t0
        try:
            await recorder.wait_received(total, timeout=STALL_S)
        except TimeoutError:
            pass
        elapsed = time.perf_counter() - t0
        await recorder.aclose()
        return {"frames": total, "publish_s": publish_s, "rate": recorder.written / elapsed,
                "received": recorder.received, "written": recorder.written,
                "dropped": recorder.bridge_dropped}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--buses", type=int, default=100)
    parser.add_argument("--window", type=int, default=20_000)
    parser.add_argument("--robots", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=10)
    args = parser.parse_args()
    from qswarm_net.transport import run

    rng = np.random.default_rng(0)
    msgs = sample_messages(rng)
    frames = [
        (keys.key_for(m, "bench", b + 1), encode(m, b + 1, i, time.time_ns()))
        for i, (b, m) in enumerate((b, m) for b in range(args.buses) for m in msgs)
    ]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        floor = floor_rate(frames, args.messages)
        file = file_rate(frames, args.messages, folder)
        print(f"floor (mcap add_message only)   {floor:>10,.0f} frames/s")
        print(f"file  (decode + McapFile.write) {file:>10,.0f} frames/s   {file / floor:5.2f} x floor")
        for mode in ("hub", "tcp"):
            bare = run(zenoh_rate(mode, args.messages, args.buses, args.window, folder,
                                  record=False))
            r = run(zenoh_rate(mode, args.messages, args.buses, args.window, folder))
            ok = r["received"] == r["written"] == args.messages and r["dropped"] == 0
            print(f"{mode:<5} (Zenoh only, counting)      {bare['rate']:>10,.0f} frames/s")
            print(f"{mode:<5} (Zenoh + recorder)          {r['rate']:>10,.0f} frames/s   "
                  f"{r['rate'] / floor:5.2f} x floor, {r['rate'] / file:5.2f} x file, "
                  f"{r['rate'] / bare['rate']:5.2f} x Zenoh only   "
                  f"received {r['received']} written {r['written']} dropped {r['dropped']} "
                  f"{'ok' if ok else 'FAILED'}")
        b = run(burst_run(args.robots, args.rounds, folder))
        ok = b["received"] == b["written"] == b["frames"] and b["dropped"] == 0
        print(f"burst ({args.robots} robots x 3 frames x {args.rounds} rounds, no flow control) "
              f"{b['rate']:,.0f} frames/s end to end; published in {b['publish_s']:.2f} s; "
              f"received {b['received']} written {b['written']} dropped {b['dropped']} "
              f"{'ok' if ok else 'FAILED'}")


if __name__ == "__main__":
    main()
