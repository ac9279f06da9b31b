"""What security costs: round latency over TLS with an identity per robot, against TCP.

Run by hand: `python bench/bench_security.py [--robots 100,1000] [--rounds 10]
[--processes 2] [--sessions 1000] [--repeat 1] [--modes tcp,tcp/robot,tls]
[--tag-robots 10000]`.

0. Frame tags. What tagging and checking one frame costs (`FrameAuth.seal` and `check`,
   keys from a real secure folder): a robot's StateReport (HMAC-SHA256/16, which only the
   coordinator checks), a PositionUpdate (Ed25519, which every neighbour checks), the
   coordinator's broadcast MixingUpdate to `--tag-robots` robots (Ed25519), and the
   bytes each adds; beside them, as a floor measured in the same run, one `hmac.digest` of
   a StateReport's tagged bytes.

1. Rounds. For each swarm size, three runs on loopback, alternating so that all see the
   same host: `tcp` (the baseline, a real `qswarm launch`: plain TCP, one Zenoh session
   per agents process, no access control), `tcp/robot` (plain TCP, but one session per
   robot, as in a secure swarm: `qswarm router` and `qswarm coordinator`, and agents
   processes that run `run_agents` with a session config per robot) and `tls` (`qswarm
   launch --secure`: mutual TLS, the router's access control, frame tags, and one session
   and certificate per agents process: `secure init --hosts P`). Round p50 is the coordinator's wall time per round (round 0 left out);
   setup the start to MissionStart. `tcp/robot` against `tcp` is what one session per
   robot costs; `tls` against `tcp/robot` what TLS and access control add.
2. Sessions. One process opens `--sessions` client sessions to one router, over TCP and
   then over mutual TLS with a certificate each: the time to open them, and the file
   descriptors and resident memory they cost in the client process and in the router.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from protocol.keys import robot_name
from qswarm_net.swarm import qswarm_command

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # for testkit


def _port() -> int:
    from testkit import free_port

    return free_port()


def _secure_folder(folder: Path, robots: int, name: str, processes: int) -> Path:
    from qswarm_net.security import init_secure, plan
    from qswarm_net.swarm import split_ids

    hosts = {f"host-{k}": ids for k, ids in enumerate(split_ids(robots, processes), start=1)}
    return init_secure(folder / name, plan(robots=robots, port=_port(), hosts=hosts),
                       force=True)


def tags(robots: int) -> list[tuple[str, int, float, float]]:
    """(frame, bytes added, seal us, check us) per kind of tagged frame."""
    from protocol import Encoding, MixingUpdate, PositionUpdate, StateReport, encode, keys
    from qswarm_net.security import frame_auth

    with tempfile.TemporaryDirectory(prefix="bench-tags-") as tmp:
        folder = _secure_folder(Path(tmp), 2, "keys", 1)
        robot, coordinator = frame_auth(folder, ["robot-1"]), frame_auth(folder, ["coordinator"])
        neighbour = frame_auth(folder, ["robot-2"])
        psi = np.zeros(8)
        psi[0] = 1.0
        ids = np.arange(1, robots + 1, dtype=np.uint32)
        cases = [
            ("StateReport (MAC)", robot, coordinator, 1, keys.robot_key("default", "quantum", 1),
             StateReport(3, Encoding.PLANE_S, psi, 0.5, 0.5, 0.2)),
            ("PositionUpdate (Ed25519)", robot, neighbour, 1,
             keys.robot_key("default", "localization", 1), PositionUpdate(1.0, 2.0, 0.3)),
            (f"MixingUpdate {robots} robots (Ed25519)", coordinator, neighbour, 0,
             keys.update_key("default", None),
             MixingUpdate(3, psi, ids, np.full(robots, 0.5))),
        ]
        rows = []
        for name, sender, receiver, node, key, message in cases:
            frame = encode(message, node, 1, time.time_ns())
            n = 2000 if len(frame) < 1000 else 200
            t0 = time.perf_counter()
            sealed = [sender.seal(node, key, frame, None) for _ in range(n)]
            seal_us = (time.perf_counter() - t0) / n * 1e6
            copies = [bytes(frame) + b"" for _ in range(n)]  # distinct objects: no memo
            t0 = time.perf_counter()
            for payload, attachment in zip(copies, sealed, strict=True):
                assert type(receiver._check(key, payload, attachment)) is tuple
            check_us = (time.perf_counter() - t0) / n * 1e6
            rows.append((name, len(sealed[0]), seal_us, check_us))
        # the floor, in the same run: one hmac.digest of a StateReport's tagged bytes (what
        # a MAC cost before keys kept their padded SHA-256 states)
        import hmac

        key, report = os.urandom(32), encode(cases[0][5], 1, 1, time.time_ns())
        message = cases[0][4].encode() + b"\0" + bytes(7) + report
        n = 20_000
        t0 = time.perf_counter()
        for _ in range(n):
            hmac.digest(key, message, "sha256")
        floor_us = (time.perf_counter() - t0) / n * 1e6
        rows.append(("hmac.digest, StateReport (floor)", 0, floor_us, floor_us))
        return rows


def _round_p50(data: dict) -> float:
    return float(np.percentile([r["wall_s"] for r in data["rounds"][1:]], 50) * 1e3)


def launched(args: argparse.Namespace, folder: Path, robots: int, secure: bool) -> dict:
    tag = f"{'tls' if secure else 'tcp'}-{robots}"
    out = folder / f"{tag}.json"
    extra = (["--secure", str(_secure_folder(folder, robots, f"sec-{tag}", args.processes))]
             if secure else [])
    t0 = time.perf_counter()
    proc = subprocess.run(
        qswarm_command("launch", "--robots", str(robots), "--processes", str(args.processes),
                "--iterations", str(args.rounds), "--tolerance", "0", "--strategy", "cptp",
                "--join-timeout", "300", "--quiet", "--json", str(out),
                "--logs", str(folder / f"logs-{tag}"), *extra),
        capture_output=True, timeout=1800)
    wall = time.perf_counter() - t0
    if proc.returncode != 0 or not out.is_file():
        return {"ok": False, "error": proc.stderr.decode()[-500:], "wall_s": wall}
    data = json.loads(out.read_text())
    return {"ok": True, "setup_s": data["time"]["setup_s"], "p50_ms": _round_p50(data),
            "reports_min": min(r["reports"] for r in data["rounds"]), "wall_s": wall}


_AGENTS = """
import asyncio, dataclasses, sys
from qswarm_net.swarm import AgentsConfig, Mission, parse_ids, run_agents
from qswarm_net.transport import SessionConfig
endpoint, ids = sys.argv[1], parse_ids(sys.argv[2])
base = SessionConfig(mode="client", connect=(endpoint,))
config = AgentsConfig(ids=ids, session=base,
                      mission=Mission.checked(strategy="cptp", join_timeout=300),
                      robot_session=lambda robot_id: base)
asyncio.run(run_agents(config))
"""


def per_robot_sessions(args: argparse.Namespace, folder: Path, robots: int) -> dict:
    """Plain TCP with one session a robot: router, coordinator and agents by hand."""
    from qswarm_net.swarm import format_ids, split_ids

    out = folder / f"tcp-robot-{robots}.json"
    endpoint = f"tcp/127.0.0.1:{_port()}"
    children = [subprocess.Popen(qswarm_command("router", "-l", endpoint), stdout=subprocess.DEVNULL)]
    try:
        time.sleep(1.0)
        coordinator = subprocess.Popen(
            qswarm_command("coordinator", "-e", endpoint, "--robots", str(robots), "--iterations",
                    str(args.rounds), "--tolerance", "0", "--strategy", "cptp",
                    "--join-timeout", "300", "--quiet", "--json", str(out)),
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        children.append(coordinator)
        for ids in split_ids(robots, args.processes):
            children.append(subprocess.Popen(
                [sys.executable, "-c", _AGENTS, endpoint, format_ids(ids)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        code = coordinator.wait(timeout=1800)
    finally:
        for child in children[::-1]:
            if child.poll() is None:
                child.terminate()
                child.wait(timeout=30)
    if code != 0 or not out.is_file():
        return {"ok": False, "error": f"coordinator exit {code}"}
    data = json.loads(out.read_text())
    return {"ok": True, "setup_s": float("nan"), "p50_ms": _round_p50(data),  # not launched
            "reports_min": min(r["reports"] for r in data["rounds"])}


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def sessions(args: argparse.Namespace, folder: Path, secure: bool) -> dict:
    """Open `args.sessions` client sessions to one router process; their cost."""
    import resource

    import zenoh

    from qswarm_net.security import SecureFolder
    from qswarm_net.transport import SessionConfig

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, min(hard, 8 * args.sessions + 512)),
                                                hard))
    n = args.sessions
    if secure:
        sec = SecureFolder.open(_secure_folder(folder, n, "sec-sessions", 1))
        router_args = ["router", "--secure", str(sec.path)]
        configs = [sec.session_config(robot_name(i)) for i in range(1, n + 1)]
    else:
        endpoint = f"tcp/127.0.0.1:{_port()}"
        router_args = ["router", "-l", endpoint]
        configs = [SessionConfig(mode="client", connect=(endpoint,))] * n
    router = subprocess.Popen(qswarm_command(*router_args), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT)
    try:
        assert router.stdout is not None
        while b"listening on" not in router.stdout.readline():
            if router.poll() is not None:
                raise RuntimeError("the router did not start")
        zconfs = [c.to_zenoh() for c in configs]
        me = os.getpid()
        base_rss, base_fds = _rss_mb(me), _fds(me)
        router_rss, router_fds = _rss_mb(router.pid), _fds(router.pid)
        opened = []
        t0 = time.perf_counter()
        for conf in zconfs:
            opened.append(zenoh.open(conf))
        open_s = time.perf_counter() - t0
        time.sleep(1.0)  # let the router settle before reading its figures
        row = {"open_s": open_s, "open_ms_each": open_s / n * 1e3,
               "client_kb_each": (_rss_mb(me) - base_rss) / n * 1024,
               "client_fds_each": (_fds(me) - base_fds) / n,
               "router_kb_each": (_rss_mb(router.pid) - router_rss) / n * 1024,
               "router_fds_each": (_fds(router.pid) - router_fds) / n}
        for session in opened:
            session.close()
        return row
    finally:
        router.terminate()
        router.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="100,1000")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--sessions", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--modes", default="tcp,tcp/robot,tls")
    parser.add_argument("--tag-robots", type=int, default=10_000)
    args = parser.parse_args()
    modes = args.modes.split(",")
    if args.tag_robots:
        print("frame tags: per frame, one thread")
        print(f"{'frame':>34} {'bytes':>6} {'seal us':>8} {'check us':>9}")
        for name, size, seal_us, check_us in tags(args.tag_robots):
            print(f"{name:>34} {size:6d} {seal_us:8.1f} {check_us:9.1f}")
        print()
    sizes = [int(n) for n in args.robots.split(",")]
    with tempfile.TemporaryDirectory(prefix="bench-security-") as tmp:
        folder = Path(tmp)
        runs: dict[tuple[int, str], list[dict]] = {}
        for n in sizes:
            for _ in range(args.repeat):  # alternate, so that all see the same host
                if "tcp" in modes:
                    runs.setdefault((n, "tcp"), []).append(launched(args, folder, n, False))
                if "tcp/robot" in modes:
                    runs.setdefault((n, "tcp/robot"), []).append(
                        per_robot_sessions(args, folder, n))
                if "tls" in modes:
                    runs.setdefault((n, "tls"), []).append(launched(args, folder, n, True))
        print(f"rounds: launch, {args.processes} agents processes, ideal, cptp, "
              f"{args.rounds} rounds; median of {args.repeat}")
        print(f"{'robots':>7} {'mode':>9} {'setup s':>8} {'round p50 ms':>13} {'x tcp':>6} "
              f"{'min reports':>12}")
        for n in sizes:
            base = [r for r in runs.get((n, "tcp"), []) if r["ok"]]
            base_p50 = float(np.median([r["p50_ms"] for r in base])) if base else float("nan")
            for mode in [m for m in ("tcp", "tcp/robot", "tls") if m in modes]:
                ok = [r for r in runs[(n, mode)] if r["ok"]]
                if not ok:
                    print(f"{n:7d} {mode:>9} failed: {runs[(n, mode)][0]['error']!r}")
                    continue
                setup = float(np.median([r["setup_s"] for r in ok]))
                p50 = float(np.median([r["p50_ms"] for r in ok]))
                shown = "-" if np.isnan(setup) else f"{setup:.2f}"
                print(f"{n:7d} {mode:>9} {shown:>8} {p50:13.2f} {p50 / base_p50:6.2f} "
                      f"{min(r['reports_min'] for r in ok):12d}")
        if args.sessions:
            print(f"\nsessions: {args.sessions} client sessions of one process on one router")
            print(f"{'mode':>5} {'open s':>8} {'ms each':>8} {'client KB':>10} "
                  f"{'client fds':>11} {'router KB':>10} {'router fds':>11}")
            for secure in (False, True):
                row = sessions(args, folder, secure)
                print(f"{'tls' if secure else 'tcp':>5} {row['open_s']:8.2f} "
                      f"{row['open_ms_each']:8.2f} {row['client_kb_each']:10.1f} "
                      f"{row['client_fds_each']:11.2f} {row['router_kb_each']:10.1f} "
                      f"{row['router_fds_each']:11.2f}")


if __name__ == "__main__":
    main()
