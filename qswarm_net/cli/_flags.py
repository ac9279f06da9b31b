"""The flags that the swarm commands share (`run`, `coordinator`, `agents`, `launch`), each
defined once so that names, defaults and help are the same everywhere."""

from __future__ import annotations

import argparse
import asyncio
import signal
from collections.abc import Awaitable, Callable


def target_arg(text: str) -> tuple[float, float]:
    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y in metres, e.g. 8,8") from None
    return (x, y)


def add_robot_flags(parser: argparse.ArgumentParser) -> None:
    """What robots and the coordinator must agree on: link, time scale, strategy, encoding,
    and the seed."""
    parser.add_argument("--link", default="ideal",
                        help="link profile name or TOML file (default ideal; see `qswarm links`)")
    from protocol import Encoding, Strategy

    parser.add_argument("--strategy", default=Strategy.HYBRID.value,
                        help=f"{', '.join(Strategy.names())} (default hybrid)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    parser.add_argument("--encoding", default=Encoding.PLANE_S.label,
                        help=f"{', '.join(Encoding.labels())} (default plane+s)")
    parser.add_argument("--time-scale", type=float, default=None,
                        help="divide every modelled link delay by this, within [1e-3, 1e4] "
                             "(default: the profile's, 1)")


def add_mission_flags(parser: argparse.ArgumentParser) -> None:
    """The coordinator's side of a mission: size, rounds, tolerance, target, update mode."""
    parser.add_argument("--robots", type=int, default=10,
                        help="number of robot agents, 1..16384 (up to 65535 with --per-robot; "
                             "default 10)")
    parser.add_argument("--iterations", type=int, default=200,
                        help="round limit (default 200; the run stops earlier at --tolerance)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="stop when the trace distance to the target is below this "
                             "(default 1e-3)")
    parser.add_argument("--target", type=target_arg, default=None, metavar="X,Y",
                        help="target position in metres (default 8,8 in the 10 x 10 m arena)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--broadcast", dest="broadcast", action="store_true", default=True,
                      help="one MixingUpdate for all robots per round (default)")
    mode.add_argument("--per-robot", dest="broadcast", action="store_false",
                      help="one MixingUpdate per robot per round")


def add_join_timeout(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--join-timeout", type=float, default=30.0, metavar="SECONDS",
                        help=f"give up (exit code 3) when {what} within this many seconds "
                             "(default 30)")


def add_output_flags(parser: argparse.ArgumentParser, *, record: bool = True) -> None:
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="write the result as JSON (- for standard output)")
    if record:
        parser.add_argument("--record", default=None, metavar="FILE",
                            help="record the swarm's traffic to an MCAP file")
        parser.add_argument("-f", "--force", action="store_true",
                            help="overwrite the --record and --json files, or the .FILE.part "
                                 "an unfinished recording left, if they exist")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, only the summary")
    parser.add_argument("--matrix", action="store_true",
                        help="print the whole final rho_swarm, not only its populations")


def add_swarm_flags(parser: argparse.ArgumentParser, *, joining: str) -> None:
    """Every flag of a mission run from the coordinator's side (`run`, `coordinator`,
    `launch`): mission, robot-side, `--join-timeout` and output flags."""
    add_mission_flags(parser)
    add_robot_flags(parser)
    add_join_timeout(parser, joining)
    add_output_flags(parser)


def swarm_config(args: argparse.Namespace, session, **extra):  # -> SwarmConfig
    """The SwarmConfig of the mission flags in `args` (errors name the flag)."""
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import SwarmConfig

    if not args.join_timeout > 0:
        raise ConfigError("join-timeout", f"{args.join_timeout!r} is not a number of seconds > 0")
    return SwarmConfig(
        robots=args.robots, link=args.link, strategy=args.strategy,
        iterations=args.iterations, tolerance=args.tolerance, seed=args.seed,
        encoding=args.encoding, target=args.target, broadcast=args.broadcast,
        time_scale=args.time_scale, swarm=session.swarm, session=session,
        join_timeout_s=args.join_timeout, **extra,
    )


def check_json_target(args: argparse.Namespace) -> None:
    """Refuse, before anything runs, a `--json` FILE that exists unless `-f/--force` (as
    `--record` does): a run must not overwrite an earlier result by accident."""
    from pathlib import Path

    from qswarm_net.errors import ConfigError

    path = getattr(args, "json", None)
    if path and path != "-" and Path(path).exists() and not getattr(args, "force", False):
        raise ConfigError("json", f"{path} exists (overwrite it with -f/--force)")


def summary_console(args: argparse.Namespace):  # -> rich.console.Console
    """Where the summary goes: standard output, or standard error when `--json -` has
    standard output for the JSON alone."""
    from rich.console import Console

    return Console(stderr=getattr(args, "json", None) == "-")


def write_json(path: str, data: dict) -> None:
    """`data` to `path` atomically, or to standard output for "-"."""
    import json
    import sys

    from qswarm_net.files import write_json_atomic

    if path == "-":
        json.dump(data, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        write_json_atomic(path, data, field="json")


async def until_signal(work: Callable[[asyncio.Event], Awaitable[int]]) -> int:
    """Run `work(stop)` with SIGINT and SIGTERM setting `stop`; its exit code."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        return await work(stop)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
