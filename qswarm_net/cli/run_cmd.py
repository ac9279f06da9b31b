"""`qswarm run`: a coordinator and N robot agents in one process, over Zenoh."""

from __future__ import annotations

import argparse
import asyncio
import gc
import signal
import sys
from typing import Any


def _target(text: str) -> tuple[float, float]:
    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y in metres, e.g. 8,8") from None
    return (x, y)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from protocol import Encoding, Strategy
    from qswarm_net.transport import add_zenoh_arguments

    parser.add_argument("--robots", type=int, default=10,
                        help="number of robot agents, 1..16384 (up to 65535 with --per-robot; "
                             "default 10)")
    parser.add_argument("--link", default="ideal",
                        help="link profile name or TOML file (default ideal; see `qswarm links`)")
    parser.add_argument("--strategy", default=Strategy.HYBRID.value,
                        help=f"{', '.join(Strategy.names())} (default hybrid)")
    parser.add_argument("--iterations", type=int, default=200,
                        help="round limit (default 200; the run stops earlier at --tolerance)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="stop when the trace distance to the target is below this "
                             "(default 1e-3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    parser.add_argument("--encoding", default=Encoding.PLANE_S.label,
                        help=f"{', '.join(Encoding.labels())} (default plane+s)")
    parser.add_argument("--target", type=_target, default=None, metavar="X,Y",
                        help="target position in metres (default 8,8 in the 10 x 10 m arena)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--broadcast", dest="broadcast", action="store_true", default=True,
                      help="one MixingUpdate for all robots per round (default)")
    mode.add_argument("--per-robot", dest="broadcast", action="store_false",
                      help="one MixingUpdate per robot per round")
    parser.add_argument("--time-scale", type=float, default=None,
                        help="divide every modelled link delay by this, within [1e-3, 1e4] "
                             "(default: the profile's, 1)")
    parser.add_argument("--topology", default="shared",
                        help="shared (one Zenoh session for all nodes, default) or clients "
                             "(a client session per node, of one router session)")
    parser.add_argument("--json", default=None, metavar="FILE", help="write the result as JSON")
    parser.add_argument("--record", default=None, metavar="FILE",
                        help="record the swarm's traffic to an MCAP file")
    parser.add_argument("-f", "--force", action="store_true",
                        help="overwrite the --record file, or the .FILE.part an unfinished "
                             "recording left, if it exists")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, only the summary")
    parser.add_argument("--matrix", action="store_true",
                        help="print the whole final rho_swarm, not only its populations")
    add_zenoh_arguments(parser)


def swarm_config_from_args(args: argparse.Namespace):  # -> SwarmConfig
    """The SwarmConfig the flags describe (errors name the flag)."""
    from qswarm_net.launch import SwarmConfig
    from qswarm_net.transport import config_from_args

    session = config_from_args(args, embedded=True)
    return SwarmConfig(
        robots=args.robots,
        link=args.link,
        strategy=args.strategy,
        iterations=args.iterations,
        tolerance=args.tolerance,
        seed=args.seed,
        encoding=args.encoding,
        target=args.target,
        broadcast=args.broadcast,
        time_scale=args.time_scale,
        swarm=session.swarm,
        session=session,
        topology=args.topology,
    )


def run(args: argparse.Namespace) -> int:
    from qswarm_net.links import profile
    from qswarm_net.transport import run as run_precise

    config = swarm_config_from_args(args)
    profile(config.link)  # a bad --link fails here, before any session opens
    return run_precise(_main(config, args))


async def _main(config: Any, args: argparse.Namespace) -> int:
    from rich.console import Console

    from qswarm_net.cli._progress import RoundProgress
    from qswarm_net.cli._summary import print_summary
    from qswarm_net.launch import open_swarm

    console = Console(stderr=True)
    loop = asyncio.get_running_loop()
    interrupted = False
    async with open_swarm(config, record=args.record, record_overwrite=args.force) as swarm:
        # The agents' long-lived objects exist now: move them out of the collector's way,
        # so that full collections during the run do not scan them (a 1 000-robot swarm's
        # round p99 drops by some 10-40 ms).
        gc.collect()
        gc.freeze()
        run_task = asyncio.ensure_future(swarm.run())

        def on_sigint() -> None:
            nonlocal interrupted
            interrupted = True
            run_task.cancel()

        loop.add_signal_handler(signal.SIGINT, on_sigint)
        loop.add_signal_handler(signal.SIGTERM, on_sigint)
        listen = ", ".join(swarm.hub.config.listen) or "connect-only"
        console.print(
            f"swarm [bold]{swarm.swarm}[/] on {listen}: "
            f"{config.robots} robots, link {swarm.link.name}, strategy {config.strategy}"
        )
        # rounds 0..iterations, shown as k/iterations
        progress = None if args.quiet else RoundProgress(console, config.iterations)
        try:
            if progress is not None:
                swarm.coordinator.on_round = progress.update
                progress.start()
            try:
                result = await run_task
            except asyncio.CancelledError:
                if not interrupted:
                    raise
                result = swarm.partial_result()
        finally:
            if progress is not None:
                progress.stop()
            loop.remove_signal_handler(signal.SIGINT)
            loop.remove_signal_handler(signal.SIGTERM)
    if interrupted:
        console.print("[yellow]interrupted: the summary covers the rounds run so far[/]")
    print_summary(Console(), result, matrix=args.matrix)
    if args.json:
        if args.json == "-":
            import json

            json.dump(result.as_dict(), sys.stdout, indent=2)
            sys.stdout.write("\n")
        else:
            result.write_json(args.json)
    return 130 if interrupted else 0


__all__ = ["add_arguments", "run", "swarm_config_from_args"]
