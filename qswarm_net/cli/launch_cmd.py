"""`qswarm launch --robots N --processes K`: a router, a coordinator and K agents processes
on this machine, supervised; one merged `--json`; per-process logs in a folder it prints.

`--file swarm.toml` gives the same settings in a file, keyed by the flags' names
(`robots = 100`, `time-scale = 20`); a flag given on the command line wins.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

FILE_KEYS = ("robots", "processes", "link", "strategy", "iterations", "tolerance", "seed",
             "encoding", "target", "broadcast", "time-scale", "join-timeout", "json", "record",
             "logs", "listen", "connect", "config", "swarm", "quiet", "secure")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_swarm_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    add_swarm_flags(parser, joining="the processes have not come together")
    parser.add_argument("--processes", type=int, default=2,
                        help="agents processes to spread the robots over (default 2)")
    parser.add_argument("--file", default=None, metavar="TOML",
                        help="the settings in a TOML file, keyed by these flags' names")
    parser.add_argument("--logs", default=None, metavar="DIR",
                        help="folder for the per-process logs (default: a new temp folder)")
    # -l: the router's endpoint; -e: endpoints the router connects to (another site's
    # router); -c: a Zenoh file every process gets; --mode: only router makes sense here
    add_zenoh_arguments(parser)
    add_secure_flags(parser, node=None)


def apply_file(args: argparse.Namespace, path: str, defaults: dict[str, Any]) -> None:
    """Set from the TOML file `path` every setting the command line left at its default."""
    import tomllib

    from qswarm_net.errors import ConfigError

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError("file", f"no such file: {path}") from None
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ConfigError("file", f"{path}: {err}") from None
    for key, value in data.items():
        name = key.replace("_", "-")
        if name not in FILE_KEYS:
            raise ConfigError(f"file: {key}", f"not a setting; allowed: {', '.join(FILE_KEYS)}")
        dest = name.replace("-", "_")
        if name == "target":
            if isinstance(value, str):
                from qswarm_net.cli._flags import target_arg

                value = target_arg(value)
            elif isinstance(value, list) and len(value) == 2:
                value = (float(value[0]), float(value[1]))
            else:
                raise ConfigError("file: target", f"{value!r} is not [x, y] or \"x,y\" in m")
        if name in ("listen", "connect") and isinstance(value, str):
            value = [value]
        expected = type(defaults.get(dest)) if defaults.get(dest) is not None else None
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if expected is not None and not isinstance(value, expected):
            raise ConfigError(f"file: {key}", f"{value!r} is not a {expected.__name__}")
        if getattr(args, dest) == defaults.get(dest):
            setattr(args, dest, value)


def _defaults() -> dict[str, Any]:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return vars(parser.parse_args([]))


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import check_json_target, swarm_config
    from qswarm_net.cli._secure import secure_folder
    from qswarm_net.errors import ConfigError
    from qswarm_net.links import profile
    from qswarm_net.swarm._launch import LaunchConfig, check_processes, default_log_dir
    from qswarm_net.swarm._router import router_config
    from qswarm_net.transport import SessionConfig, free_port
    from qswarm_net.transport import run as run_loop

    if args.file:
        apply_file(args, args.file, _defaults())
    if args.mode not in (None, "router"):
        raise ConfigError("mode", f"{args.mode!r}: launch starts a router; its processes are "
                                  "its clients (leave --mode out)")
    listen = list(args.listen)
    if len(listen) > 1:
        raise ConfigError("listen", "launch takes one router endpoint (one -l)")
    folder = secure_folder(args)
    if folder is not None:
        router, args.swarm = _secure_router(folder, args), folder.swarm
    elif listen:
        from qswarm_net.swarm._join import check_listen_ports

        router = listen[0]
        check_listen_ports(SessionConfig(listen=(router,)))
    else:
        router = f"tcp/127.0.0.1:{free_port()}"
    session = router_config(SessionConfig(swarm=args.swarm, listen=(router,)))
    config = swarm_config(args, session)
    check_json_target(args)
    profile(config.link)
    link = config.link
    if Path(link).suffix == ".toml":  # the children run elsewhere: give them the full path
        config = _replace_link(config, str(Path(link).resolve()))
    if args.config and not Path(args.config).is_file():
        raise ConfigError("config", f"no such Zenoh config file: {args.config}")
    check_processes(config.robots, args.processes)  # before any folder is made
    log_dir = Path(args.logs).resolve() if args.logs else default_log_dir()
    launch_config = LaunchConfig(swarm=config, processes=args.processes, router=router,
                                 log_dir=log_dir, upstream=tuple(args.connect),
                                 zenoh_config=None if not args.config
                                 else str(Path(args.config).resolve()),
                                 record=None if not args.record else str(Path(args.record)
                                                                        .resolve()),
                                 record_overwrite=args.force,
                                 secure=None if folder is None else str(folder.path))
    return run_loop(_main(launch_config, args))


def _secure_router(folder, args: argparse.Namespace) -> str:
    """The endpoint of the secure folder's one router; ConfigError if it has several, if
    `-l` is given (the router's config names its endpoint) or if the port is busy."""
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm._join import check_listen_ports
    from qswarm_net.transport import SessionConfig

    if args.listen:
        raise ConfigError("listen", "with --secure the router listens where its config in "
                                    "the secure folder says; leave -l out")
    if len(folder.routers) != 1:
        raise ConfigError("secure", f"launch runs one router; {folder.path} has "
                                    f"{len(folder.routers)} (make it with --routers 1)")
    if args.swarm not in ("default", folder.swarm):
        raise ConfigError("swarm", f"{args.swarm!r} is not the swarm of {folder.path} "
                                   f"({folder.swarm!r})")
    router = next(iter(folder.routers.values()))
    check_listen_ports(SessionConfig(listen=(router,)))
    return router


def _replace_link(config, link: str):
    import dataclasses

    return dataclasses.replace(config, link=link)


async def _main(cfg, args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal, write_json
    from qswarm_net.swarm._launch import launch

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
            if args.json:
                write_json(args.json, merged)
        say(f"logs in {cfg.log_dir}")
        return code

    return await until_signal(work)


__all__ = ["FILE_KEYS", "add_arguments", "apply_file", "run"]
