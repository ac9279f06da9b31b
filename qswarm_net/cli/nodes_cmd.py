"""`qswarm nodes`: who is in a running swarm (from liveliness) and each robot's latest status."""

from __future__ import annotations

import argparse
import queue
import sys
import time
from typing import Any

from qswarm_net.cli._live import (
    JsonLines,
    Tap,
    add_live_arguments,
    check_seconds,
    live_config,
    message_fields,
    open_zenoh,
    require_coordinator,
)
from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--wait", type=float, default=2.0, metavar="S",
                        help="wait up to S seconds for every robot's StatusUpdate (default 2; "
                             "robots send one every status period)")
    parser.add_argument("--watch", action="store_true",
                        help="after the snapshot, follow joins and leaves until Ctrl-C")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="with --watch, stop after S seconds")
    add_live_arguments(parser)


def _node_of(key: str) -> tuple[str, int] | None:
    """("robot", id) or ("coordinator", 0) for a liveliness key, None for any other key."""
    from protocol import ProtocolError, keys

    try:
        parsed = keys.parse_key(key)
    except ProtocolError:
        return None
    if parsed.family != "alive" or parsed.node is None:
        return None
    return ("coordinator" if key.endswith("/coordinator") else "robot", parsed.node)


def _alive(zsession: Any, pattern: str, timeout: float) -> set[tuple[str, int]]:
    from qswarm_net.transport import query_live_tokens

    nodes = set()
    for key in query_live_tokens(zsession, pattern, timeout=timeout):
        node = _node_of(key)
        if node is not None:
            nodes.add(node)
    return nodes


def _statuses(tap: Tap, robots: set[int], wait: float) -> dict[int, tuple[Any, float]]:
    """The latest StatusUpdate of each robot (and when it came), waiting up to `wait` s for
    one from every robot in `robots`."""
    from protocol import ProtocolError, StatusUpdate, decode

    latest: dict[int, tuple[Any, float]] = {}
    for frame in tap.frames(time.monotonic() + wait):
        try:
            env = decode(frame.data)
        except ProtocolError:
            continue
        if isinstance(env.message, StatusUpdate):
            latest[env.sender] = (env, frame.t)
            if robots <= latest.keys():
                break
    return latest


def _node_json(role: str, node: int, status: tuple[Any, float] | None, now: float) -> dict:
    obj: dict[str, Any] = {"role": role, "id": node}
    if role == "robot":
        obj["status"] = None if status is None else {
            **message_fields(status[0].message), "age_s": round(now - status[1], 3),
            "stamp_ns": status[0].stamp_ns}
    return obj


def _node_text(obj: dict) -> str:
    if obj["role"] == "coordinator":
        return f"coordinator {obj['id']:>6}"
    status = obj["status"]
    if status is None:
        return f"robot       {obj['id']:>6}  (no status yet)"
    from protocol import RobotMode

    return (f"robot       {obj['id']:>6}  battery {status['battery']:5.1%}  "
            f"{RobotMode(status['mode']).name:<9}  error {status['error_code']}  "
            f"({status['age_s']:.1f} s ago)")


def run(args: argparse.Namespace) -> int:
    import zenoh

    from protocol import keys

    check_seconds("wait", args.wait, zero=True)
    check_seconds("duration", args.duration)
    config = live_config(args)
    out = JsonLines(args.json)
    zsession = open_zenoh(config, args.connect_timeout)
    events: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
    try:
        heard = require_coordinator(zsession, config, args.connect_timeout)
        tap = Tap(zsession, keys.family_pattern(config.swarm, "status"), auth=config.auth)
        watcher = None
        if args.watch:  # declared before the snapshot, so that no change falls in between
            watcher = zsession.liveliness().declare_subscriber(
                keys.alive_pattern(config.swarm),
                zenoh.handlers.Callback(lambda s: events.put((str(s.key_expr), s.kind)),
                                        indirect=False))
        nodes = _alive(zsession, keys.alive_pattern(config.swarm), timeout=max(args.wait, 1.0))
        nodes |= {node for node in map(_node_of, list(heard)) if node is not None}
        robots = {n for role, n in nodes if role == "robot"}
        latest = _statuses(tap, robots, args.wait)
        tap.close()
        now = time.monotonic()
        for role, node in sorted(nodes):
            obj = _node_json(role, node, latest.get(node), now)
            out.emit(obj, _node_text(obj))
        if out.text:
            print(f"{len(robots)} robots, "
                  f"{'a' if ('coordinator', 0) in nodes else 'no'} coordinator in swarm "
                  f"{config.swarm}", file=sys.stderr, flush=True)
        if watcher is not None:
            _watch(events, nodes, args, out)
            watcher.undeclare()
    finally:
        zsession.close()
        out.close()
    return ExitCode.OK


def _watch(events: queue.SimpleQueue, nodes: set[tuple[str, int]],
           args: argparse.Namespace, out: JsonLines) -> None:
    import zenoh

    end = None if args.duration is None else time.monotonic() + args.duration
    while end is None or time.monotonic() < end:
        wait = 0.2 if end is None else max(0.0, min(0.2, end - time.monotonic()))
        try:
            key, kind = events.get(timeout=wait)
        except queue.Empty:
            continue
        node = _node_of(key)
        if node is None:
            continue
        joined = kind == zenoh.SampleKind.PUT
        if joined == (node in nodes):
            continue  # already in the snapshot (or already gone)
        (nodes.add if joined else nodes.discard)(node)
        event = {"event": "join" if joined else "leave", "role": node[0], "id": node[1],
                 "time_ns": time.time_ns()}
        out.emit(event, f"{event['event']:<5} {node[0]} {node[1]}")
