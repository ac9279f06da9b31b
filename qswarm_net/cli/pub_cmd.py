"""`qswarm pub KIND JSON`: put one typed message into a running swarm, for experiments."""

from __future__ import annotations

import argparse
import json
import sys
import time

from qswarm_net.cli._live import (
    JsonLines,
    add_live_arguments,
    check_seconds,
    envelope_json,
    live_config,
    open_zenoh,
    zenoh_reason,
)
from qswarm_net.errors import ConfigError, ExitCode

PUB_SENDER = 2**32 - 1
"""The default sender id of `qswarm pub`: the largest u32, which no robot of `qswarm run`
uses (robots are 1..N, the coordinator 0)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", metavar="KIND",
                        help="a message class (StatusUpdate) or kind code (1); "
                             "`qswarm interface` lists them")
    parser.add_argument("message", metavar="JSON",
                        help="the message's fields as a JSON object, as `qswarm echo --json` "
                             "prints them (enums by code or name); - reads standard input")
    parser.add_argument("--key", default=None,
                        help="the key to publish on (default: the message's own key, with "
                             "the sender of --sender; updates go to update/all)")
    parser.add_argument("--sender", dest="sender", type=int, default=PUB_SENDER, metavar="ID",
                        help=f"the sender id in the envelope (default {PUB_SENDER}, "
                             "an id no robot uses); --as is the secure identity, as on every "
                             "command")
    parser.add_argument("--seq", type=int, default=None, metavar="N",
                        help="the sequence number (default: the wall clock in ms, mod 2**32, "
                             "so that successive messages count up)")
    parser.add_argument("--wait", type=float, default=2.0, metavar="S",
                        help="wait up to S seconds for a subscriber of the key (default 2)")
    add_live_arguments(parser)


def _check_key(key: str) -> str:
    import zenoh

    try:
        keyexpr = str(zenoh.KeyExpr(key))
    except (zenoh.ZError, TypeError, ValueError) as err:
        raise ConfigError("key", f"{key!r} is not a Zenoh key ({zenoh_reason(err)})") from None
    if "*" in keyexpr or "$" in keyexpr:
        raise ConfigError("key", f"{key!r} is a pattern; give one key, "
                                 "e.g. qswarm/default/status/9")
    return keyexpr


def _wait_matching(publisher, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not publisher.matching_status.matching:
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def run(args: argparse.Namespace) -> int:
    from protocol import U32_MAX, decode, encode, keys
    from qswarm_net.checks import check_whole
    from qswarm_net.cli._interface import message_from_json, resolve_kind
    from qswarm_net.transport import FAMILY_QOS

    cls = resolve_kind(args.kind)
    text = sys.stdin.read() if args.message == "-" else args.message
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError("json", f"not JSON: {err}") from None
    message = message_from_json(cls, obj)
    check_whole("sender", args.sender, 0, U32_MAX)
    if args.seq is not None:
        check_whole("seq", args.seq, 0, U32_MAX)
    check_seconds("wait", args.wait, zero=True)
    config = live_config(args)
    key = _check_key(args.key) if args.key else keys.key_for(message, config.swarm, args.sender)
    if getattr(args, "secure", None):
        from qswarm_net.security import forbidden_puts

        if forbidden_puts(config.swarm, args.as_node, [key]):
            raise ConfigError("node", f"{args.as_node} may not publish on {key}: the routers "
                                      "would drop it (docs/security.md)")
    auth = config.auth
    if auth is not None and not auth.can_send(None, key):
        raise ConfigError("as", f"{args.as_node} holds no frame-tag key for {key}: receivers "
                                "in a secure swarm would refuse the frame (publish --as the "
                                "node that sends on it)")
    seq = (time.time_ns() // 1_000_000) & U32_MAX if args.seq is None else args.seq
    zsession = open_zenoh(config, args.connect_timeout)
    try:
        publisher = zsession.declare_publisher(key, **FAMILY_QOS[cls.FAMILY].publisher_options())
        matched = _wait_matching(publisher, args.wait)
        frame = encode(message, sender=args.sender, seq=seq, stamp_ns=time.time_ns())
        publisher.put(frame, attachment=None if auth is None else auth.seal_named(key, frame))
        publisher.undeclare()
    finally:
        zsession.close()
    if not matched:
        print(f"qswarm pub: warning: nothing subscribed to {key} within {args.wait:g} s; "
              "the message went nowhere", file=sys.stderr, flush=True)
    out = JsonLines(args.json)
    out.emit(envelope_json(key, decode(frame)))
    out.close()
    if out.text:
        print(f"published {cls.__name__} from {args.sender} #{seq} on {key} ({len(frame)} B)",
              file=sys.stderr, flush=True)
    return ExitCode.OK
