"""What Zenoh's liveliness costs a swarm's joining: tokens against the number of watchers.

Run by hand: `python bench/bench_liveliness.py [--tokens N] [--processes P] [--watchers 1,2,4,9]`.

A router and P client processes declaring N tokens between them (a swarm's robots over
agents processes), and W watcher processes, each with a liveliness subscriber on the
tokens (a coordinator, and any other node that watches the whole swarm: gateways, `qswarm
nodes`). Each row is one run with W watchers, its processes started fresh; the figure is
the wall time from the start of the declaring processes until the last watcher has seen
every token, and its ratio to the one-watcher run of the same invocation (the floor).
Why it is here: a gateway that watched the swarm's liveliness made each token cost nine
deliveries where the coordinator alone needs one (docs/distributed.md, "Gateway mode").
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time

import zenoh

PREFIX = "bench-liveliness/alive/robot"


def _config(mode: str, endpoint: str) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    where = "listen/endpoints" if mode == "router" else "connect/endpoints"
    config.insert_json5(where, json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config


def _router(endpoint: str) -> None:
    with zenoh.open(_config("router", endpoint)):
        threading.Event().wait()


def _declare(endpoint: str, lo: int, hi: int) -> None:
    with zenoh.open(_config("client", endpoint)) as session:
        tokens = [session.liveliness().declare_token(f"{PREFIX}/{i}") for i in range(lo, hi)]
        print(len(tokens), flush=True)
        threading.Event().wait()


def _watch(endpoint: str, tokens: int) -> None:
    seen: set[str] = set()
    done = threading.Event()

    def on_sample(sample: zenoh.Sample) -> None:
        seen.add(str(sample.key_expr))
        if len(seen) >= tokens:
            done.set()

    with zenoh.open(_config("client", endpoint)) as session:
        session.liveliness().declare_subscriber(f"{PREFIX}/*", on_sample, history=True)
        print("ready", flush=True)
        done.wait(600)
        print(len(seen), time.time(), flush=True)


def _run(tokens: int, processes: int, watchers: int, port: int) -> float:
    """Wall seconds from the declarers' start until every watcher has every token."""
    endpoint = f"tcp/127.0.0.1:{port}"
    me = [sys.executable, __file__]
    started: list[subprocess.Popen] = []
    try:
        started.append(subprocess.Popen([*me, "--role", "router", "--endpoint", endpoint]))
        time.sleep(1.0)  # the router listens (a failed connect is retried by the clients)
        watching = [subprocess.Popen([*me, "--role", "watch", "--endpoint", endpoint,
                                      "--tokens", str(tokens)], stdout=subprocess.PIPE,
                                     text=True) for _ in range(watchers)]
        started += watching
        for w in watching:
            assert w.stdout is not None and w.stdout.readline().strip() == "ready"
        t0 = time.time()
        started += [subprocess.Popen([*me, "--role", "declare", "--endpoint", endpoint,
                                      "--range", f"{k * tokens // processes}:"
                                                 f"{(k + 1) * tokens // processes}"],
                                     stdout=subprocess.DEVNULL) for k in range(processes)]
        last = t0
        for w in watching:
            assert w.stdout is not None
            count, at = w.stdout.readline().split()
            if int(count) < tokens:
                raise RuntimeError(f"a watcher saw {count} of {tokens} tokens in 600 s")
            last = max(last, float(at))
        return last - t0
    finally:
        for p in started:
            p.kill()
            p.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tokens", type=int, default=10_000)
    parser.add_argument("--processes", type=int, default=8)
    parser.add_argument("--watchers", default="1,2,4,9")
    parser.add_argument("--port", type=int, default=17_611)
    parser.add_argument("--role", choices=("router", "declare", "watch"), help="internal")
    parser.add_argument("--endpoint", help="internal")
    parser.add_argument("--range", help="internal: lo:hi of the tokens to declare")
    args = parser.parse_args()
    if args.role == "router":
        return _router(args.endpoint)
    if args.role == "declare":
        lo, hi = map(int, args.range.split(":"))
        return _declare(args.endpoint, lo, hi)
    if args.role == "watch":
        return _watch(args.endpoint, args.tokens)
    counts = sorted({1, *(int(w) for w in args.watchers.split(","))})
    print(f"{args.tokens} tokens from {args.processes} processes")
    print("| watchers | every watcher has every token | x one watcher |")
    print("|---:|---:|---:|")
    floor = None
    for watchers in counts:
        wall = _run(args.tokens, args.processes, watchers, args.port)
        floor = wall if floor is None else floor
        print(f"| {watchers} | {wall:.1f} s | {wall / floor:.1f} |", flush=True)


if __name__ == "__main__":
    main()
