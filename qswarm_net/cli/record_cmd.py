"""`qswarm record FILE`: record a running swarm's traffic to an MCAP file, as its own process."""

from __future__ import annotations

import argparse
import asyncio
import math
import signal
import sys
from typing import Any

from qswarm_net.errors import ConfigError, ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._live import add_connect_timeout
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    parser.add_argument("file", metavar="FILE", help="the MCAP file to write (e.g. run.mcap)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds (default: on Ctrl-C or SIGTERM)")
    parser.add_argument("--keys", default=None, metavar="EXPR",
                        help="the key expression to record (default qswarm/<swarm>/**)")
    parser.add_argument("--meta", action="append", default=[], metavar="NAME=VALUE",
                        help="an entry of the file's qswarm metadata, e.g. profile=wifi "
                             "(repeatable)")
    parser.add_argument("--until-complete", action="store_true",
                        help="stop once the swarm's MissionComplete is recorded, after "
                             "--linger")
    parser.add_argument("--linger", type=float, default=1.0, metavar="S",
                        help="with --until-complete, go on for S seconds after MissionComplete "
                             "for what it overtook: it travels at the highest priority "
                             "(default 1)")
    parser.add_argument("-f", "--force", action="store_true",
                        help="overwrite FILE, or the .FILE.part an unfinished recording left, "
                             "if it exists")
    add_zenoh_arguments(parser)
    add_secure_flags(parser, node="observer")
    add_connect_timeout(parser)


def _metadata(args: argparse.Namespace, config: Any) -> dict[str, str]:
    entries = {  # the recorder adds the provenance (versions, commit, host, command line)
        "source": "qswarm record",
        "zenoh_mode": config.mode,
        "connect": ",".join(config.connect),
        "listen": ",".join(config.listen),
    }
    for item in args.meta:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ConfigError("meta", f"{item!r} is not NAME=VALUE")
        entries[name] = value
    return entries


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._live import check_seconds, live_config
    from qswarm_net.recording import check_keys
    from qswarm_net.transport import run as run_loop

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError("duration", f"{args.duration!r} must be a number of seconds > 0")
    if args.keys is not None:
        check_keys(args.keys)
    check_seconds("linger", args.linger, zero=True)
    config = live_config(args)  # the live verbs' defaults: tcp/127.0.0.1:7447, swarm default
    metadata = _metadata(args, config)
    return run_loop(_main(args, config, metadata))


async def _wait_coordinator(session: Any, config: Any, timeout: float) -> None:
    """Return once the swarm's coordinator is alive; `no_coordinator`'s UnreachableError,
    naming the swarms seen, after `timeout` s."""
    from qswarm_net.cli._live import no_coordinator
    from qswarm_net.transport import coordinator_alive, live_swarms

    try:
        await session.wait_coordinator(timeout=timeout)
        return
    except TimeoutError:
        if await coordinator_alive(session):
            return
    raise no_coordinator(config, timeout, await live_swarms(session))


async def _main(args: argparse.Namespace, config: Any, metadata: dict[str, str]) -> int:
    from protocol import MissionComplete
    from qswarm_net.cli._live import open_session_retrying
    from qswarm_net.recording import start_recorder

    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    # Ctrl-C while connecting is a KeyboardInterrupt (exit 130); once connected, it stops
    # the recording cleanly.
    async with open_session_retrying(config, args.connect_timeout) as session:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        try:
            recorder = await start_recorder(
                session, args.file, keys=args.keys, metadata=metadata, overwrite=args.force
            )
            if args.until_complete:
                def on_written(key: str, env: Any) -> None:
                    if isinstance(env.message, MissionComplete):
                        recorder.on_written = None
                        loop.call_later(args.linger, stop.set)

                recorder.on_written = on_written
            until = "MissionComplete or Ctrl-C" if args.until_complete else "Ctrl-C"
            print(f"recording {recorder.keys} to {args.file} (until {until})",
                  file=sys.stderr, flush=True)
            found = asyncio.ensure_future(
                _wait_coordinator(session, config, args.connect_timeout))
            stopped = asyncio.ensure_future(stop.wait())
            failed = asyncio.ensure_future(recorder.wait_failure())
            try:
                await asyncio.wait([found, stopped, failed],
                                   return_when=asyncio.FIRST_COMPLETED)
            finally:
                stopped.cancel()
                failed.cancel()
                if not found.done():  # stopped (Ctrl-C) or failed first: finish as usual
                    found.cancel()
                    await asyncio.gather(found, return_exceptions=True)
            if not found.cancelled():
                if found.exception() is not None:
                    await recorder.discard()  # no swarm to record: leave no file
                    raise found.exception()
                # subscribed already: what the coordinator sent before comes from it now
                await recorder.catch_up()
            try:
                waits = [asyncio.ensure_future(stop.wait()),
                         asyncio.ensure_future(recorder.wait_failure())]
                try:
                    await asyncio.wait(waits, timeout=args.duration,
                                       return_when=asyncio.FIRST_COMPLETED)
                finally:
                    for task in waits:
                        task.cancel()
            finally:
                path = await recorder.aclose()
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
        print(
            f"wrote {recorder.written} messages to {path} ({recorder.rejected} rejected, "
            f"{sum(recorder.refused.values())} refused for their tags, "
            f"{recorder.bridge_dropped} dropped, {recorder.fragments} fragments)",
            file=sys.stderr, flush=True,
        )
    return ExitCode.OK
