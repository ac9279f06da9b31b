"""`qswarm echo FAMILY|KEYEXPR`: print a running swarm's messages, decoded, as they come."""

from __future__ import annotations

import argparse
import sys
import time

from qswarm_net.cli._live import (
    JsonLines,
    Tap,
    add_live_arguments,
    check_seconds,
    envelope_json,
    live_config,
    mission_start_frames,
    open_zenoh,
    refused_note,
    require_coordinator,
    topic_keyexpr,
)
from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", metavar="FAMILY|KEYEXPR",
                        help="a family (status, localization, task, motion, info, roles, "
                             "global, quantum, update) or a key expression, e.g. "
                             "'qswarm/default/**'")
    parser.add_argument("-n", "--count", type=int, default=None, metavar="N",
                        help="stop after N messages")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds")
    add_live_arguments(parser)


def _text_value(value) -> str:
    """A field for a person: enums by name, numbers to 6 digits, vectors in brackets."""
    import enum

    import numpy as np

    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "c" and not value.imag.any():
            value = value.real
        if value.dtype.kind == "c":
            return "[" + " ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in value) + "]"
        return "[" + " ".join(f"{v:.4g}" for v in value.tolist()) + "]"
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    return str(value)


def _text(key: str, env) -> str:
    from qswarm_net.cli._interface import field_names

    message = env.message
    fields = " ".join(f"{name}={_text_value(getattr(message, name))}"
                      for name in field_names(type(message)))
    return f"{key} {type(message).__name__} from {env.sender} #{env.seq}: {fields}"


def run(args: argparse.Namespace) -> int:
    import zenoh

    from protocol import MissionStart, ProtocolError, decode, keys
    from qswarm_net.checks import check_whole


    if args.count is not None:
        check_whole("count", args.count, 1)
    check_seconds("duration", args.duration)
    config = live_config(args)
    keyexpr = topic_keyexpr(config.swarm, args.topic)
    out = JsonLines(args.json)
    zsession = open_zenoh(config, args.connect_timeout)
    shown = malformed = 0
    starts: set[tuple[int, int, int]] = set()  # MissionStart shown: (sender, seq, stamp)
    try:
        require_coordinator(zsession, config, args.connect_timeout)
        tap = Tap(zsession, keyexpr, auth=config.auth)
        global_key = keys.global_key(config.swarm)
        if zenoh.KeyExpr(keyexpr).intersects(zenoh.KeyExpr(global_key)):
            # subscribed first: a MissionStart sent before now comes from the coordinator,
            # one sent from now on live (shown once if both)
            for frame in mission_start_frames(zsession, config.swarm, auth=config.auth,
                                              refused=tap.refused):
                tap.inject(global_key, frame)
        print(f"echoing {keyexpr} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        for frame in tap.frames(deadline):
            try:
                env = decode(frame.data)
            except ProtocolError as err:
                malformed += 1
                out.emit({"key": frame.key, "error": str(err), "bytes": len(frame.data)},
                         f"{frame.key} malformed ({len(frame.data)} B): {err}")
                continue
            if isinstance(env.message, MissionStart):
                ident = (env.sender, env.seq, env.stamp_ns)
                if ident in starts:
                    continue
                starts.add(ident)
            out.emit(envelope_json(frame.key, env), lambda: _text(frame.key, env))  # noqa: B023
            shown += 1
            if args.count is not None and shown >= args.count:
                break
        tap.close()
    finally:
        zsession.close()
        out.close()
    if malformed or tap.dropped or tap.incomplete:
        print(f"{malformed} malformed frames, {tap.dropped} samples dropped (output too slow), "
              f"{tap.incomplete} fragmented frames incomplete", file=sys.stderr, flush=True)
    note = refused_note(tap.refused)
    if note is not None:
        print(note, file=sys.stderr, flush=True)
    return ExitCode.OK
