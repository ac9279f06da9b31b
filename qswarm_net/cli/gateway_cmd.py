"""`qswarm gateway --site K --gateways N`: the gateway of one site of a swarm in gateway mode,
alone in its process, until the coordinator says MissionComplete (exit 0) or SIGINT or
SIGTERM (exit 130).

It hears its site's robots' StateReports (robot i is in site i mod N), checks them as the
coordinator does, and sends the coordinator one PartialDensity a round (docs/distributed.md).
The coordinator waits for every site's gateway before it starts the mission; `qswarm launch`
starts one of these per site by itself, and starts one again if it crashes. With `--secure
DIR` it is the folder's node `gateway-K`: it checks its site's robots' report tags with
their MAC keys, which it holds, and tags its partials with its own (docs/security.md).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_json_flag, add_mission_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    parser.add_argument("--site", type=int, required=True, metavar="K",
                        help="the site this gateway serves, 0..gateways - 1 (robot i is in "
                             "site i mod gateways)")
    add_mission_flags(parser)
    add_json_flag(parser, "the gateway's report (its partials, the reports it refused), when "
                          "it stops,")
    add_zenoh_arguments(parser, swarm=False)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import mission_from_args, run_swarm_process
    from qswarm_net.cli._secure import check_secure_gateways, check_secure_link, session_from_args
    from qswarm_net.quantum import limit_blas_threads
    from qswarm_net.security import gateway_name
    from qswarm_net.swarm import check_site, mission_link

    limit_blas_threads(1)
    mission = mission_from_args(args)
    args.swarm = mission.swarm
    check_site(mission, args.site)  # a site the mission has not: exit 2, before any session
    check_secure_gateways(args, mission.gateways)
    check_secure_link(args, mission_link(mission))
    session = session_from_args(args, embedded=True, node=gateway_name(args.site))
    return run_swarm_process(_main(mission, session, args), mission)


async def _main(mission, session, args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal, write_json
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm import run_gateway

    def ready(text: str) -> None:
        print(text, flush=True)

    async def work(stop) -> int:
        report = await run_gateway(mission, args.site, session=session, stop=stop,
                                   on_ready=ready)
        counters = report["counters"]
        refused = {k: v for k, v in counters.items() if k not in ("partials",)}
        print(f"gateway of site {args.site} stopped: {counters.get('partials', 0)} partials "
              f"sent; refused {refused or 'none'}", flush=True)
        if args.json:
            write_json(args.json, report)
        return ExitCode.OK if report["complete"] else ExitCode.INTERRUPTED

    return await until_signal(work)


__all__ = ["add_arguments", "run"]
