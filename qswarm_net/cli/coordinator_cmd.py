"""`qswarm coordinator --robots N`: the global node alone in its process.

It announces the mission, waits for N robots (exit code 3 after `--join-timeout`), runs the
mission, writes the `--json` of docs/cli.md and exits 0 when the mission completes. Started
while a mission is under way (its predecessor died), it resumes that mission.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_swarm_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    add_swarm_flags(parser, joining="the robots have not joined")
    parser.add_argument("--channel", choices=("local", "shared"), default="local",
                        help="shared: every process's frames go through the swarm's channel "
                             "service (`qswarm channel`), one radio channel for the whole "
                             "swarm; local: each process models its own (default local)")
    add_zenoh_arguments(parser)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import check_json_target, swarm_config
    from qswarm_net.cli._secure import session_from_args
    from qswarm_net.links import profile
    from qswarm_net.quantum import limit_blas_threads
    from qswarm_net.transport import run as run_loop

    limit_blas_threads(1)  # a swarm's math is small: a second BLAS thread only spins

    session = session_from_args(args, embedded=True, node="coordinator")
    config = swarm_config(args, session, channel=args.channel)
    check_json_target(args)
    profile(config.link)  # a bad --link fails here, before any session opens
    return run_loop(_main(config, args))


async def _main(config, args: argparse.Namespace) -> int:
    from rich.console import Console

    from qswarm_net.cli._flags import summary_console, until_signal, write_json
    from qswarm_net.cli._progress import RoundProgress
    from qswarm_net.cli._summary import print_summary
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm._coordinator import run_coordinator

    console = Console(stderr=True)
    endpoints = ", ".join(config.session.listen_endpoints()
                          or config.session.connect_endpoints())
    progress = None if args.quiet else RoundProgress(console, config.iterations + 1)

    def on_start(text: str) -> None:
        console.print(f"coordinator of swarm [bold]{config.swarm}[/] on {endpoints}: {text}")
        if progress is not None:
            progress.start()

    async def work(stop) -> int:
        try:
            run = await run_coordinator(
                config, stop=stop, on_start=on_start,
                say=lambda text: console.print(f"coordinator: {text}"),
                on_round=None if progress is None else progress.update,
                record=args.record, record_overwrite=args.force,
            )
        finally:
            if progress is not None:
                progress.stop()
        if run.interrupted:
            console.print("[yellow]interrupted: the summary covers the rounds run so far[/]")
        print_summary(summary_console(args), run.result, matrix=args.matrix)
        if args.json:
            write_json(args.json, run.result)
        return ExitCode.INTERRUPTED if run.interrupted else ExitCode.OK

    return await until_signal(work)


__all__ = ["add_arguments", "run"]
