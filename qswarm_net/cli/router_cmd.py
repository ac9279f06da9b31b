"""`qswarm router`: a Zenoh router for swarms, until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.transport import add_zenoh_arguments

    add_zenoh_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal
    from qswarm_net.processes._errors import EXIT_INTERRUPTED
    from qswarm_net.processes._router import run_router
    from qswarm_net.transport import config_from_args
    from qswarm_net.transport import run as run_loop

    session = config_from_args(args, embedded=True)

    def ready(endpoints: list[str]) -> None:
        print(f"router for swarm {session.swarm} listening on {', '.join(endpoints)}",
              flush=True)

    async def work(stop) -> int:
        await run_router(session, stop, on_ready=ready)
        print("router stopped", flush=True)
        return EXIT_INTERRUPTED

    return run_loop(until_signal(work))


__all__ = ["add_arguments", "run"]
