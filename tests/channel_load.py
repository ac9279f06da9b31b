"""A Poisson load on a swarm's radio channel from one process: the test and the bench of the
channel shared across processes (tests/integration/test_channel_processes.py,
bench/bench_channel.py) run it as real processes with `run_split`.

    python tests/channel_load.py --ids 1-40 --link lora-sf7 --rate 0.1 \
        --duration 60 [--channel shared -e tcp/127.0.0.1:PORT] --json OUT

Each node sends PositionUpdates at exponential gaps of mean 1/`rate` modelled seconds,
drawn from (seed, node) alone, for `duration` modelled seconds from a common start, then
waits for its last frame. The start is a wall-clock instant, so that every process of a
run offers its load over the same interval: `--start-at UNIX_S`, or else the process
prints `ready` once its nodes are set up and reads the instant from a line `go UNIX_S` on
its standard input. The JSON holds what the senders saw: frames
offered, frames that went out, drops by cause and each frame's modelled transmit delay.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import resource
import selectors
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from protocol import PositionUpdate

__all__ = ["ALPHA", "compare", "ks_bound", "ks_distance", "main", "proportion_z",
           "run_load", "run_split"]

ALPHA = 1e-5
"""Significance of each comparison (two-sided)."""
Z_CRIT = 4.4172
"""The two-sided standard-normal quantile for ALPHA."""
KS_C = math.sqrt(-math.log(ALPHA / 2) / 2)
VARIANCE_INFLATION = 3.0
"""Variance of a delivered count against the binomial's: a collision kills two frames or
more at once, so outcomes are not independent."""
KS_SAMPLE_FRACTION = 0.25
"""The effective share of independent delays: one sender's consecutive delays are tied
through its queue, duty-cycle wait and backoff."""


def proportion_z(k1: int, n1: int, k2: int, n2: int) -> float:
    """|z| of the difference of two proportions k/n, with the inflated variance."""
    p1, p2 = k1 / n1, k2 / n2
    var = VARIANCE_INFLATION * (p1 * (1 - p1) / n1 + p2 * (1 - p2) / n2)
    return abs(p1 - p2) / math.sqrt(max(var, 1e-300))


def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The two-sample Kolmogorov-Smirnov statistic: the largest gap between the ECDFs."""
    a, b = np.sort(a), np.sort(b)
    x = np.concatenate([a, b])
    fa = np.searchsorted(a, x, side="right") / len(a)
    fb = np.searchsorted(b, x, side="right") / len(b)
    return float(np.max(np.abs(fa - fb)))


def ks_bound(n: int, m: int) -> float:
    """The KS distance that samples of n and m delays stay below with probability
    1 - ALPHA when drawn from one distribution (with the effective sample sizes)."""
    n_eff, m_eff = n * KS_SAMPLE_FRACTION, m * KS_SAMPLE_FRACTION
    return KS_C * math.sqrt((n_eff + m_eff) / (n_eff * m_eff))


DELAY_RESOLUTION_S = 1e-6
"""Delays are compared to the microsecond: many are equal in the model (a lone frame's delay
is its airtime), and clocks of several processes add rounding of 1e-15 s that would
otherwise split those ties and show up as a KS distance."""


def compare(a: dict, b: dict) -> dict:
    """Two runs' results side by side: delivery z and KS distance, with their bounds."""
    da = np.round(np.asarray(a["delays_s"]) / DELAY_RESOLUTION_S)
    db = np.round(np.asarray(b["delays_s"]) / DELAY_RESOLUTION_S)
    return {"z": proportion_z(a["sent"], a["offered"], b["sent"], b["offered"]),
            "z_bound": Z_CRIT, "ks": ks_distance(da, db), "ks_bound": ks_bound(len(da), len(db))}


LEAD_S = 1.0
"""Real seconds ahead of its time each frame is handed to its radio (with its arrival
time): a process that stalls for less than this still offers its load on time."""


async def _node(tx, put, make_frame, rng: np.random.Generator, profile, start_loop: float,
                base_s: float, duration_s: float, rate: float, offered: list[int]) -> None:
    """One node's frames at start + t, t on its radio's modelled clock as base_s + t."""
    loop = asyncio.get_running_loop()
    t = float(rng.exponential(1.0 / rate))
    sends = []
    while t < duration_s:
        when = start_loop + profile.modelled_to_real(t) - LEAD_S
        delay = when - loop.time()
        if delay > 0:
            await asyncio.sleep(delay)
        offered[0] += 1
        frame = make_frame(float(rng.random()), float(rng.random()))
        sends.append(asyncio.ensure_future(tx.send(frame, put, arrival_s=base_s + t)))
        t += float(rng.exponential(1.0 / rate))
    await asyncio.gather(*sends)


async def run_load(args: argparse.Namespace) -> dict:
    """Offer the load of `args` (see the module's flags); the senders' counters.

    Each node's frames go straight to its radio (a `TxShaper` on this process's medium, or
    its `ChannelTx` on the shared channel) with their arrival time, then to Zenoh.
    """
    from protocol import encode, keys
    from qswarm_net.links import LinkStats, TxShaper, profile, with_options
    from qswarm_net.swarm import parse_ids
    from qswarm_net.transport import SessionConfig, connect_channel, open_session

    ids = parse_ids(args.ids)
    link = with_options(profile(args.link), time_scale=args.time_scale, seed=args.seed)
    config = SessionConfig(swarm=args.swarm, connect=tuple(args.connect),
                           listen=tuple(args.listen))
    async with open_session(config) as session:
        if args.channel == "shared":
            session.commons.channel = await connect_channel(
                session, link, client=f"load-{ids[0]}", timeout=args.timeout)
        stats = {i: LinkStats(keep_samples=10**6) for i in ids}
        if session.commons.channel is not None:
            radios = {i: session.commons.channel.transmitter(i, stats[i]) for i in ids}
        else:
            medium = session.medium_for(link)
            radios = {i: TxShaper(link, medium, node_id=i, stats=stats[i]) for i in ids}
        loop = asyncio.get_running_loop()
        if args.virtual:
            start_loop = loop.time() + LEAD_S
        else:
            start_at = args.start_at
            if start_at is None:
                print("ready", flush=True)
                line = await loop.run_in_executor(None, sys.stdin.readline)
                start_at = float(line.split()[1])
            start_loop = loop.time() + (start_at - time.time())
            if start_loop - LEAD_S < loop.time():
                raise SystemExit(f"channel_load: the start {start_at} has passed")
        if session.commons.channel is not None:   # the swarm's clock, from the service
            base_s = link.real_to_modelled(start_loop - session.commons.channel.epoch)
        else:                                     # this process's medium: t = 0 at start
            session.medium_for(link).epoch = start_loop
            base_s = 0.0
        offered = [0]

        def node_parts(i: int):
            key = keys.robot_key(session.swarm, PositionUpdate.FAMILY, i)
            seq = [0]   # per node: a frame's size (msgpack ints) must not depend on the split

            def make_frame(x: float, y: float) -> bytes:
                seq[0] += 1
                return encode(PositionUpdate(x=x, y=y, heading=0.0), i, seq[0], time.time_ns())

            def put(payload: bytes, attachment: bytes | None) -> None:
                session.put_raw(key, payload, attachment=attachment)
            return put, make_frame

        tasks = []
        for i in ids:
            put, make_frame = node_parts(i)
            tasks.append(_node(radios[i], put, make_frame, np.random.default_rng([args.seed, i]),
                               link, start_loop, base_s, args.duration, args.rate, offered))
        await asyncio.gather(*tasks)
        merged = LinkStats.merged(stats.values())
        shared = session.commons.channel is not None
        result = {
            "ids": list(ids), "channel": args.channel, "virtual": args.virtual,
            "offered": offered[0], "sent": merged.frames_sent, "drops": dict(merged.drops),
            "delays_s": list(merged.tx_delay.samples),
            "collisions": None if shared else session.medium_for(link).stats.collisions,
        }
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="channel_load", description=__doc__.split("\n")[0])
    parser.add_argument("--ids", required=True)
    parser.add_argument("--link", required=True)
    parser.add_argument("--time-scale", type=float, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate", type=float, required=True,
                        help="frames per modelled second per node")
    parser.add_argument("--duration", type=float, required=True, help="modelled seconds")
    parser.add_argument("--start-at", type=float, default=None,
                        help="wall-clock start, s (default: read `go UNIX_S` from stdin)")
    parser.add_argument("--channel", choices=("local", "shared"), default="local")
    parser.add_argument("--virtual", action="store_true",
                        help="one process on a virtual clock (local channel): the model's "
                             "exact answer, whatever the host's load")
    parser.add_argument("--swarm", default="load")
    parser.add_argument("-e", "--connect", action="append", default=[])
    parser.add_argument("-l", "--listen", action="append", default=[])
    parser.add_argument("--timeout", type=float, default=20.0)
    parser.add_argument("--json", required=True)
    args = parser.parse_args(argv)
    from qswarm_net.files import write_json_atomic
    from qswarm_net.transport import run

    if args.virtual:
        if args.channel != "local":
            parser.error("--virtual models the channel in this process: --channel local")
        from qswarm_net.links import VirtualClockLoop

        with asyncio.Runner(loop_factory=VirtualClockLoop) as runner:
            result = runner.run(run_load(args))
    else:
        result = run(run_load(args))
    if args.json == "-":
        json.dump(result, sys.stdout)
    else:
        write_json_atomic(args.json, result, field="json")
    return 0


def _read_line(name: str, proc: subprocess.Popen, want: str, log: Path,
               deadline: float) -> None:
    """Read `proc`'s standard output until a line starts with `want`; RuntimeError naming
    `name` if it ends first or `deadline` (time.monotonic) passes."""
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not sel.select(left):
                raise RuntimeError(f"{name} did not say {want!r} in time")
            line = proc.stdout.readline()
            if not line:
                raise RuntimeError(f"{name} exited with {proc.wait()} before {want!r}: "
                                   f"{log.read_text()[-2000:]}")
            if line.startswith(want):
                return


def run_split(folder, *, link: str, splits: list[str], channel: str, rate: float,
              duration: float, time_scale: float | None = None, seed: int = 0,
              timeout: float = 120.0, lag_s: float | None = None,
              virtual: bool = False) -> dict:
    """Run the load over one process per id range of `splits` (real processes), with a
    channel service when `channel` is "shared" (`virtual`: one process on a virtual clock,
    the model's exact answer); the merged result of the processes, plus the service's
    report under "service". Each process is started and stopped by testkit's process
    helpers (by its own pid, with a timeout).

    Raises RuntimeError naming the process that failed or timed out.
    """
    from testkit import free_port, process, qswarm_process  # not needed by the children

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_before = usage.ru_utime + usage.ru_stime
    wall_before = time.monotonic()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    swarm = f"load{os.getpid()}x{free_port()}"
    common = ["--link", link, "--seed", str(seed)]
    if time_scale is not None:
        common += ["--time-scale", repr(time_scale)]
    deadline = time.monotonic() + timeout
    shared = channel == "shared"
    with contextlib.ExitStack() as stack:
        def log(name: str):
            return stack.enter_context(open(folder / f"{name}.log", "w"))

        connect: list[str] = []
        service = None
        if shared:
            endpoint = f"tcp/127.0.0.1:{free_port()}"
            lag = ["--channel-lag", repr(lag_s)] if lag_s is not None else []
            service = stack.enter_context(qswarm_process(
                "channel", *common, "--swarm", swarm, "-l", endpoint, "--json",
                str(folder / "channel.json"), *lag, stdout=subprocess.PIPE,
                stderr=log("channel")))
            _read_line("channel", service, "channel of swarm", folder / "channel.log",
                       deadline)
            connect = ["-e", endpoint]
        procs: list[tuple[str, subprocess.Popen]] = []
        for k, ids in enumerate(splits):
            name = f"load-{k + 1}"
            procs.append((name, stack.enter_context(process(
                [sys.executable, __file__, "--ids", ids, *common, "--rate", repr(rate),
                 "--duration", repr(duration), "--channel", channel, "--swarm", swarm,
                 *connect, "--json", str(folder / f"{name}.json"),
                 *(["--virtual"] if virtual else [])],
                grace=5.0, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                stderr=log(name)))))
        if not virtual:
            for name, proc in procs:
                _read_line(name, proc, "ready", folder / f"{name}.log", deadline)
            go = f"go {time.time() + 0.5 + LEAD_S!r}\n"
            for _, proc in procs:
                assert proc.stdin is not None
                proc.stdin.write(go)
                proc.stdin.flush()
        for name, proc in procs:
            try:
                code = proc.wait(max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                raise RuntimeError(f"{name} did not finish within {timeout:g} s") from None
            if code != 0:
                raise RuntimeError(f"{name} exited with {code}: "
                                   f"{(folder / (name + '.log')).read_text()[-2000:]}")
        # leaving the block stops the service (SIGINT): it writes its report and ends
    parts = [json.loads((folder / f"load-{k + 1}.json").read_text())
             for k in range(len(splits))]
    out = {"offered": sum(p["offered"] for p in parts), "sent": sum(p["sent"] for p in parts),
           "drops": {c: sum(p["drops"][c] for p in parts) for c in parts[0]["drops"]},
           "delays_s": [d for p in parts for d in p["delays_s"]], "processes": len(parts)}
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    out["cpu_s"] = usage.ru_utime + usage.ru_stime - cpu_before
    out["wall_s"] = time.monotonic() - wall_before
    if service is not None:
        if service.returncode != 130:
            raise RuntimeError(f"the channel service exited with {service.returncode}: "
                               f"{(folder / 'channel.log').read_text()[-2000:]}")
        out["service"] = json.loads((folder / "channel.json").read_text())
    return out


if __name__ == "__main__":
    sys.exit(main())
