"""`qswarm coordinator --robots N`: the global node alone in its process.

It announces the mission, waits for N robots (exit code 3 after `--join-timeout`), runs the
mission, writes the `--json` of docs/cli.md and exits 0 when the mission completes. Started
while a mission is under way (its predecessor died), it resumes that mission.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_mission_flags, add_output_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    add_mission_flags(parser)
    add_output_flags(parser)
    add_zenoh_arguments(parser, swarm=False)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import check_json_target, mission_from_args, run_swarm_process
    from qswarm_net.cli._secure import check_secure_link, session_from_args
    from qswarm_net.quantum import limit_blas_threads
    from qswarm_net.swarm import mission_link

    limit_blas_threads(1)  # a swarm's math is small: a second BLAS thread only spins

    mission = mission_from_args(args)
    args.swarm = mission.swarm
    session = session_from_args(args, embedded=True, node="coordinator")
    check_json_target(args)
    # a bad --link fails here, before any session opens (with --secure, one without room
    # for an auth block)
    check_secure_link(args, mission_link(mission))
    return run_swarm_process(_main(mission, session, args), mission)


async def _main(mission, session, args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import console as make_console
    from qswarm_net.cli._flags import summary_console, until_signal, write_json
    from qswarm_net.cli._progress import RoundProgress
    from qswarm_net.cli._summary import print_summary
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm import run_coordinator

    console = make_console(stderr=True)  # unwrapped in a log file or a pipe
    endpoints = ", ".join(session.listen_endpoints() or session.connect_endpoints())
    progress = None if args.quiet else RoundProgress(console, mission.iterations + 1)

    def on_start(text: str) -> None:
        console.print(f"coordinator of swarm [bold]{mission.swarm}[/] on {endpoints}: {text}")
        if progress is not None:
            progress.start()

    async def work(stop) -> int:
        try:
            run = await run_coordinator(
                mission, session=session, stop=stop, on_start=on_start,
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
