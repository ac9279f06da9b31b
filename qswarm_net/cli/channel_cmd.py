"""`qswarm channel --link lora-sf7`: the shared radio channel of a swarm split over
processes, until SIGINT or SIGTERM.

Agents and coordinator processes started with `--channel shared` submit every frame to it:
contention, duty cycle and retries are then modelled once for the whole swarm, in modelled
time, as in one process (docs/links.md). `qswarm launch` starts one by itself. With
`--secure DIR` it is the folder's node `channel`.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_json_flag, add_mission_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.swarm import DEFAULT_LAG_S, LAG_RANGE
    from qswarm_net.transport import add_zenoh_arguments

    # the swarm's link, time scale and seed: give the swarm's mission file, or these
    add_mission_flags(parser, only=("link", "time_scale", "seed", "swarm"))
    parser.add_argument("--channel-lag", type=float, default=DEFAULT_LAG_S, metavar="SECONDS",
                        help="real seconds the channel's decisions trail the clock, within "
                             f"[{LAG_RANGE[0]:g}, {LAG_RANGE[1]:g}]: longer than any frame's "
                             f"trip to the service (default {DEFAULT_LAG_S:g})")
    add_json_flag(parser, "what the channel carried, when it stops,")
    add_zenoh_arguments(parser, swarm=False)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import mission_from_args
    from qswarm_net.cli._secure import secure_folder, session_from_args
    from qswarm_net.swarm import ChannelConfig, run_channel

    mission = mission_from_args(args)
    args.swarm = mission.swarm
    folder = secure_folder(args)
    secure = folder is not None
    session = session_from_args(args, embedded=True, node="channel" if secure else None)
    config = ChannelConfig(session=session, mission=mission, lag_s=args.channel_lag,
                           secure=secure, hosts={} if folder is None else dict(folder.hosts))
    config.profile()  # a bad --link or --time-scale fails here, before any session opens
    return run_channel(lambda: _main(config, args), lag_s=config.lag_s)


async def _main(config, args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal, write_json
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm import serve_channel

    def ready(link: str) -> None:
        print(f"channel of swarm {config.session.swarm} on {link} "
              f"(decisions {config.lag_s * 1e3:g} ms behind the clock)", flush=True)

    async def work(stop) -> int:
        report = await serve_channel(config, stop, on_ready=ready)
        print(f"channel stopped: {report.frames} frames from {report.senders} nodes, "
              f"{report.late} late, {report.stats.get('collisions', 0)} collisions",
              flush=True)
        if args.json:
            write_json(args.json, report.as_dict())
        return ExitCode.INTERRUPTED

    return await until_signal(work)


__all__ = ["add_arguments", "run"]
