"""`qswarm replay FILE`: put a recording back on Zenoh with its recorded timing."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from typing import Any

from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._live import add_connect_timeout
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    parser.add_argument("file", metavar="FILE", help="an MCAP recording")
    parser.add_argument("-r", "--rate", type=float, default=1.0, metavar="R",
                        help="playback speed: recorded delays are divided by R (default 1)")
    parser.add_argument("--loop", action="store_true",
                        help="start again after the end, until Ctrl-C")
    parser.add_argument("--keys", default=None, metavar="EXPR",
                        help="only replay topics matching this key expression")
    parser.add_argument("--delay", type=float, default=0.5, metavar="S",
                        help="seconds to wait before each pass, for subscribers to connect "
                             "(default 0.5)")
    add_zenoh_arguments(parser)
    add_secure_flags(parser, node="observer")
    add_connect_timeout(parser)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._live import check_seconds
    from qswarm_net.cli._secure import secure_folder, session_from_args
    from qswarm_net.recording import check_keys, check_replay_options
    from qswarm_net.transport import run as run_loop

    check_replay_options(args.rate, args.delay)
    check_seconds("connect_timeout", args.connect_timeout, zero=True)
    if args.keys is not None:
        check_keys(args.keys)
    config = session_from_args(args, embedded=True)
    folder = secure_folder(args)
    if folder is not None:
        check_replay_identity(args, folder.swarm, config.auth)
    return run_loop(_main(args, config))


def check_replay_identity(args: argparse.Namespace, swarm: str, auth: Any = None) -> None:
    """Refuse (ConfigError "as") a replay of topics the `--as` node may not publish on, or
    holds no frame-tag key for (`auth`): the routers, or the receivers, would drop them,
    and a replay that half happens misleads."""
    import zenoh

    from qswarm_net.errors import ConfigError
    from qswarm_net.recording import summarize
    from qswarm_net.security import forbidden_puts

    topics = [row["topic"] for row in summarize(args.file)["channels"]]
    if args.keys is not None:
        wanted = zenoh.KeyExpr(args.keys)
        topics = [t for t in topics if wanted.intersects(zenoh.KeyExpr(t))]
    forbidden = forbidden_puts(swarm, args.as_node, sorted(set(topics)))
    if forbidden:
        raise ConfigError("as", f"{args.as_node} may not publish on {forbidden[0]} "
                                f"({len(forbidden)} of the {len(set(topics))} topics to "
                                "replay): select its own with --keys, or replay --as the "
                                "node that sent them")
    if auth is not None:
        untagged = [t for t in sorted(set(topics)) if not auth.can_send(None, t)]
        if untagged:
            raise ConfigError("as", f"{args.as_node} holds no frame-tag key for "
                                    f"{untagged[0]} ({len(untagged)} of the "
                                    f"{len(set(topics))} topics to replay): receivers in a "
                                    "secure swarm would refuse them; replay --as the node "
                                    "that sent them")


async def _main(args: argparse.Namespace, config: Any) -> int:
    from qswarm_net.cli._live import open_session_retrying
    from qswarm_net.recording import ReplayStats, replay

    loop = asyncio.get_running_loop()
    interrupted = False
    stats = ReplayStats()
    async with open_session_retrying(config, args.connect_timeout) as session:
        where = (", ".join(config.listen_endpoints() or config.connect_endpoints())
                 or "the configured endpoints")
        print(f"replaying {args.file} at rate {args.rate:g} on {where} (Ctrl-C to stop)",
              file=sys.stderr, flush=True)
        task = asyncio.ensure_future(replay(
            session, args.file, rate=args.rate, loop=args.loop, keys=args.keys,
            delay=args.delay, stats=stats,
        ))

        def on_signal() -> None:
            nonlocal interrupted
            interrupted = True
            task.cancel()

        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, on_signal)
        try:
            try:
                await task
            except asyncio.CancelledError:
                if not interrupted:
                    raise
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
    passes = f", {stats.passes} passes" if args.loop else ""
    print(f"published {stats.published} messages{passes}"
          + (f", at most {stats.max_late_s * 1e3:.1f} ms late" if stats.passes else ""),
          file=sys.stderr, flush=True)
    return ExitCode.INTERRUPTED if interrupted and not args.loop else ExitCode.OK
