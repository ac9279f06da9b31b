"""A whole swarm's round against the raw-zenoh floor of the same traffic, by size.

Run by hand: `python bench/bench_swarm.py [--sizes 100,1000,10000] [--links ideal]
[--rounds 20] [--repeats 2] [--modes run,launch] [--processes 8]`.

For each size the script alternates, `--repeats` times, two measurements:

- the floor: two zenoh-python sessions in this process (one listening, one connected to
  it), nothing of ours. One session puts N StateReport-sized frames, one per robot key;
  the other counts them in a callback and, once all N are in, puts one broadcast of the
  size of a MixingUpdate for N robots; its arrival makes the first session put the next N
  frames. A floor round is from the broadcast until the N-th frame is in.
- ours: a real `qswarm run`-style swarm (coordinator + N agents in one process, over
  Zenoh on loopback; `--modes run`), in a child process of its own so that its RSS is its
  own; or `qswarm launch` over `--processes` agents processes (`--modes launch`; its RSS is
  the largest process's, and since RUSAGE_CHILDREN only grows, of every launch so far), with the tolerance at 0 so that every round is measured. A round is the
  coordinator's wall time from the start of its collection until its updates are sent,
  i.e. until every robot has reported. Round 0 (the mission start) is left out. Setup is
  the wall time before round 0 (sessions, agents, joining).

It prints, per size and link: the floor's round p50, ours p50 and p99, the ratio of the
p50s (medians over the repeats), p99/p50, the ratio of the CPU time per round (the whole
process, every thread: less sensitive than wall time to other jobs on the machine), setup,
the child's peak RSS and the fewest reports in a round. Other traffic of the swarm (move intents, periodic status) is part of
ours, not of the floor. A mode is one entry in MODES: a function (robots, link, rounds) ->
the same dict as `measure_run`.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPORT_BYTES = 89  # a StateReport of plane+s amplitudes (docs/protocol.md)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # for testkit


def mixing_bytes(robots: int) -> int:
    """The frame size of a MixingUpdate for `robots` robots."""
    from protocol import MixingUpdate, encode

    msg = MixingUpdate(0, np.full(8, 8**-0.5, dtype=np.complex128),
                       np.arange(1, robots + 1, dtype=np.uint32), np.full(robots, 0.5))
    return len(encode(msg, 0, 0, time.time_ns()))


class Put:
    """Puts on one key with `Session.put` on a prepared key expression: as fast as a
    declared publisher's put, and 10 000 of them need no declaration (which zenoh makes
    slower the more publishers a session has)."""

    def __init__(self, zsession: object, key: str) -> None:
        import zenoh

        self._z, self._key = zsession, zenoh.KeyExpr(key)
        self._block = zenoh.CongestionControl.BLOCK  # as our reports: none may be dropped

    def put(self, payload: bytes) -> None:
        self._z.put(self._key, payload, congestion_control=self._block)


def measure_floor(robots: int, rounds: int, port: int) -> dict:
    """Round times of the raw-zenoh floor (see the module docstring), seconds."""
    import zenoh

    def config(**endpoints: str) -> zenoh.Config:
        conf = zenoh.Config()
        conf.insert_json5("scouting/multicast/enabled", "false")
        for name, endpoint in endpoints.items():
            conf.insert_json5(f"{name}/endpoints", json.dumps([endpoint]))
        return conf

    endpoint = f"tcp/127.0.0.1:{port}"
    robots_side = zenoh.open(config(listen=endpoint))
    coordinator_side = zenoh.open(config(connect=endpoint))
    report, broadcast = b"r" * REPORT_BYTES, b"m" * mixing_bytes(robots)
    pubs = [Put(robots_side, f"floor/quantum/{i}") for i in range(1, robots + 1)]
    update_pub = coordinator_side.declare_publisher(
        "floor/update/all", congestion_control=zenoh.CongestionControl.BLOCK)
    times: list[float] = []
    cpu: list[float] = []  # the process's CPU time (every thread) at each round's end
    state = {"count": 0, "t0": 0.0}
    done, ready = threading.Event(), threading.Event()

    def on_update(sample: object) -> None:  # the robots' side: everyone answers
        for pub in pubs:
            pub.put(report)

    def on_report(sample: object) -> None:  # the coordinator's side
        state["count"] += 1
        if state["count"] < robots:
            return
        state["count"] = 0
        now = time.perf_counter()
        cpu.append(time.process_time())
        if state["t0"]:
            times.append(now - state["t0"])
        else:
            ready.set()
        if len(times) >= rounds:
            done.set()
            return
        state["t0"] = time.perf_counter()
        update_pub.put(broadcast)

    subs = [
        robots_side.declare_subscriber("floor/update/all",
                                       zenoh.handlers.Callback(on_update, indirect=False)),
        coordinator_side.declare_subscriber("floor/quantum/*",
                                            zenoh.handlers.Callback(on_report, indirect=False)),
    ]
    try:
        deadline = time.monotonic() + 30.0
        while not ready.is_set() and time.monotonic() < deadline:  # until routes are up
            state["count"] = 0
            on_update(None)
            ready.wait(0.5)
        if not done.wait(60.0 + rounds * robots * 1e-4):
            raise RuntimeError(f"the floor of {robots} robots did not finish its rounds")
    finally:
        for sub in subs:
            sub.undeclare()
        coordinator_side.close()
        robots_side.close()
    walls = np.array(times)
    return {"p50_ms": float(np.median(walls) * 1e3),
            "p99_ms": float(np.percentile(walls, 99) * 1e3),
            "cpu_ms": float(np.median(np.diff(cpu)) * 1e3)}


def measure_run(robots: int, link: str, rounds: int, *, host: bool = True) -> dict:
    """Ours: `qswarm run`'s swarm, in a child process (its own RSS); without `host`, one
    `RobotAgent` per robot (the per-robot reference) instead of the robots host."""
    out = subprocess.run(
        [sys.executable, __file__, "--child", str(robots), "--links", link,
         "--rounds", str(rounds), *([] if host else ["--per-robot"])],
        capture_output=True, text=True, timeout=600 + robots * 0.1,
    )
    if out.returncode != 0:
        raise RuntimeError(f"the run of {robots} robots failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


PROCESSES = [8]  # agents processes of `launch` (set by --processes)


def measure_launch(robots: int, link: str, rounds: int) -> dict:
    """Ours over processes: `qswarm launch` (a router, a coordinator and K agents
    processes). RSS is the largest of the processes (the children's peak)."""
    import tempfile

    from testkit import run_qswarm

    with tempfile.TemporaryDirectory() as folder:
        out_json = f"{folder}/launch.json"
        t0 = time.perf_counter()
        proc = run_qswarm("launch", "--robots", str(robots), "--processes", str(PROCESSES[0]),
                          "--iterations", str(rounds), "--tolerance", "0", "--link", link,
                          "--strategy", "cptp", "--quiet", "--join-timeout", "300",
                          "--json", out_json, timeout=900 + robots * 0.1)
        total = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"the launch of {robots} robots failed:\n{proc.stderr[-2000:]}")
        data = json.loads(Path(out_json).read_text())
    walls = np.array([r["wall_s"] for r in data["rounds"][1:]])
    reports = [r["reports"] for r in data["rounds"]]
    return {
        "p50_ms": float(np.median(walls) * 1e3),
        "p99_ms": float(np.percentile(walls, 99) * 1e3),
        "setup_s": total - float(sum(r["wall_s"] for r in data["rounds"])),
        "rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
        "reports_min": min(reports),
        "rounds": len(reports),
        "cpu_ms": float("nan"),  # spread over processes: not measured
    }


MODES: dict[str, Callable[[int, str, int], dict]] = {
    "run": measure_run,
    "run-per-robot": lambda robots, link, rounds: measure_run(robots, link, rounds, host=False),
    "launch": measure_launch,
}
"""How each mode runs a swarm of N robots: in one process (its reference robots on the
robots host, or one `RobotAgent` each), or over processes."""


def child(robots: int, link: str, rounds: int, *, host: bool = True) -> None:
    """One swarm run in this process; prints its figures as one JSON line."""
    import gc

    from qswarm_net.quantum import limit_blas_threads
    from qswarm_net.swarm import Mission, open_swarm
    from qswarm_net.transport import SessionConfig, run

    from testkit import free_port

    limit_blas_threads(1)  # as `qswarm run` does it
    cpu: list[float] = []  # the process's CPU time (every thread) at each round's end

    async def run_swarm(mission: Mission, session: SessionConfig):  # as `qswarm run` does it
        async with open_swarm(mission, session=session, host=host) as swarm:
            gc.collect()
            gc.freeze()
            return await swarm.run(on_round=lambda record: cpu.append(time.process_time()))

    swarm = f"bench{robots}{link.replace('-', '')}"
    session = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    mission = Mission.checked(robots=robots, link=link, strategy="cptp", iterations=rounds,
                              tolerance=0.0, swarm=swarm, join_timeout=300.0)
    t0 = time.perf_counter()
    result = run(run_swarm(mission, session))
    total = time.perf_counter() - t0
    walls = np.array([r["wall_s"] for r in result.rounds[1:]])
    reports = [r["reports"] for r in result.rounds]
    print(json.dumps({
        "p50_ms": float(np.median(walls) * 1e3),
        "p99_ms": float(np.percentile(walls, 99) * 1e3),
        "setup_s": total - float(sum(r["wall_s"] for r in result.rounds)),
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "reports_min": min(reports),
        "rounds": len(reports),
        "cpu_ms": float(np.median(np.diff(cpu)) * 1e3),  # from round 0's end: rounds 1..
    }))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,10000")
    parser.add_argument("--links", default="ideal")
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--modes", default="run", help=f"of {', '.join(MODES)}")
    parser.add_argument("--processes", type=int, default=8, help="agents processes of launch")
    parser.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--per-robot", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    PROCESSES[0] = args.processes
    if args.child:
        child(args.child, args.links, args.rounds, host=not args.per_robot)
        return
    from testkit import free_port

    print(f"{'mode':>13} {'robots':>7} {'link':>8} {'floor ms':>9} {'p50 ms':>9} {'p99 ms':>9} "
          f"{'p50/floor':>9} {'p99/p50':>8} {'cpu/floor':>9} {'setup s':>8} {'RSS MB':>7}  "
          "reports")
    for mode in args.modes.split(","):
        for link in args.links.split(","):
            for robots in (int(n) for n in args.sizes.split(",")):
                rounds = args.rounds if robots < 10_000 else min(args.rounds, 5)
                floors, ours = [], []
                for _ in range(args.repeats):  # alternate, so that both see the same load
                    floors.append(measure_floor(robots, max(rounds, 10), free_port()))
                    ours.append(MODES[mode](robots, link, rounds))
                floor = float(np.median([f["p50_ms"] for f in floors]))
                p50 = float(np.median([o["p50_ms"] for o in ours]))
                p99 = float(np.median([o["p99_ms"] for o in ours]))
                setup = float(np.median([o["setup_s"] for o in ours]))
                rss = max(o["rss_mb"] for o in ours)
                fewest = min(o["reports_min"] for o in ours)
                cpu_ratio = float(np.median([o["cpu_ms"] for o in ours])
                                  / np.median([f["cpu_ms"] for f in floors]))
                print(f"{mode:>13} {robots:>7} {link:>8} {floor:>9.1f} {p50:>9.1f} {p99:>9.1f} "
                      f"{p50 / floor:>9.1f} {p99 / p50:>8.2f} {cpu_ratio:>9.1f} {setup:>8.1f} "
                      f"{rss:>7.0f}  {'all' if fewest == robots else f'fewest {fewest}'}",
                      flush=True)
                for f, o in zip(floors, ours, strict=True):
                    print(f"{'':>31} repeat: floor {f['p50_ms']:.1f} ms ({f['cpu_ms']:.1f} ms "
                          f"CPU), ours {o['p50_ms']:.1f} / {o['p99_ms']:.1f} ms "
                          f"({o['cpu_ms']:.1f} ms CPU), ratio {o['p50_ms'] / f['p50_ms']:.1f}, "
                          f"setup {o['setup_s']:.1f} s", flush=True)


if __name__ == "__main__":
    main()
