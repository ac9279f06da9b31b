"""`qswarm launch --robots N --processes K`: a router, a coordinator and K agents processes
on this machine, supervised; one merged `--json`; per-process logs in a folder it prints.

`--file mission.toml` gives the mission in a file, keyed by the flags' names (`robots = 100`,
`time_scale = 20`); a flag given on the command line wins, whatever its value. The children
are handed the mission itself, as a JSON file in the log folder.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_mission_flags, add_output_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    # a link but ideal gets the swarm's one channel service by itself: no --channel
    add_mission_flags(parser, exclude=("channel",))
    add_output_flags(parser)
    parser.add_argument("--processes", type=int, default=2,
                        help="agents processes to spread the robots over (default 2)")
    parser.add_argument("--logs", default=None, metavar="DIR",
                        help="folder for the per-process logs (default: a new temp folder)")
    # -l: the router's endpoint; -e: endpoints the router connects to (another site's
    # router); -c: a Zenoh file every process gets; --mode: only router makes sense here
    add_zenoh_arguments(parser, swarm=False)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import check_json_target, mission_from_args
    from qswarm_net.cli._secure import check_secure_gateways, check_secure_link, secure_folder
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import (
        LaunchConfig,
        absolute_robot_entries,
        absolute_spec,
        check_listen_ports,
        check_processes,
        check_robot_constructors,
        default_log_dir,
        mission_link,
    )
    from qswarm_net.transport import SessionConfig, env_endpoints, free_port
    from qswarm_net.transport import run as run_loop

    mission = mission_from_args(args)
    if args.mode not in (None, "router"):
        raise ConfigError("mode", f"{args.mode!r}: launch starts a router; its processes are "
                                  "its clients (leave --mode out)")
    # the router is where the swarm is found: QSWARM_CONNECT's (first) endpoint without -l
    listen = list(args.listen) or list(env_endpoints()[:1])
    if len(listen) > 1:
        raise ConfigError("listen", "launch takes one router endpoint (one -l)")
    folder = secure_folder(args)
    if folder is not None:
        router = _secure_router(folder, mission.swarm, args)
        mission = mission.replace(swarm=folder.swarm)
    elif listen:
        router = listen[0]
        check_listen_ports(SessionConfig(listen=(router,)))
    else:
        router = f"tcp/127.0.0.1:{free_port()}"
    check_json_target(args)
    # a bad --link fails here, before any process starts (with --secure, one without room
    # for an auth block); a robot class that does not load too; the children load the files
    # by the same rule
    check_secure_link(args, mission_link(mission))
    check_secure_gateways(args, mission.gateways)
    mission = mission.replace(robot=absolute_robot_entries(mission.robot),
                              strategy=absolute_spec(mission.strategy))
    asyncio.run(check_robot_constructors(mission))  # a class that cannot be built: exit 2
    if Path(mission.link).suffix == ".toml":  # the children's folder may differ: a full path
        mission = mission.replace(link=str(Path(mission.link).resolve()))
    if args.config and not Path(args.config).is_file():
        raise ConfigError("config", f"no such Zenoh config file: {args.config}")
    check_processes(mission.robots, args.processes)  # before any folder is made
    log_dir = Path(args.logs).resolve() if args.logs else default_log_dir()
    launch_config = LaunchConfig(mission=mission, processes=args.processes, router=router,
                                 log_dir=log_dir, upstream=tuple(args.connect),
                                 zenoh_config=None if not args.config
                                 else str(Path(args.config).resolve()),
                                 record=None if not args.record else str(Path(args.record)
                                                                        .resolve()),
                                 record_overwrite=args.force,
                                 secure=None if folder is None else str(folder.path))
    return run_loop(_main(launch_config, args))


def _secure_router(folder, swarm: str, args: argparse.Namespace) -> str:
    """The endpoint of the secure folder's one router; ConfigError if it has several, if
    `-l` is given (the router's config names its endpoint), if the mission names another
    swarm or if the port is busy."""
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import check_listen_ports
    from qswarm_net.transport import SessionConfig

    if args.listen:
        raise ConfigError("listen", "with --secure the router listens where its config in "
                                    "the secure folder says; leave -l out")
    if len(folder.routers) != 1:
        raise ConfigError("secure", f"launch runs one router; {folder.path} has "
                                    f"{len(folder.routers)} (make it with --routers 1)")
    if swarm not in ("default", folder.swarm):
        raise ConfigError("swarm", f"{swarm!r} is not the swarm of {folder.path} "
                                   f"({folder.swarm!r})")
    router = next(iter(folder.routers.values()))
    check_listen_ports(SessionConfig(listen=(router,)))
    return router


async def _main(cfg, args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal, write_json
    from qswarm_net.swarm import host_warning, launch

    def say(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    async def work(stop) -> int:
        merged, code = await launch(cfg, stop=stop, say=say)
        if merged is not None:
            if not args.quiet:
                from qswarm_net.cli._flags import summary_console
                from qswarm_net.cli._summary import print_summary

                print_summary(summary_console(args), merged, matrix=args.matrix)
            rows = [f"  {p['name']:<12} pid {p['pid']:<8} robots {p['robots']:<6} exit "
                    f"{p['exit_code']}" for p in merged["processes"]]
            say("processes:\n" + "\n".join(rows))
            warning = host_warning(merged.get("host") or {},
                                   time_scale=float(merged["config"]["time_scale"]),
                                   modelled_s=float(merged["time"]["modelled_s"]))
            if warning is not None:
                say(warning)
            if args.json:
                write_json(args.json, merged)
        say(f"logs in {cfg.log_dir}")
        return code

    return await until_signal(work)


__all__ = ["add_arguments", "run"]
