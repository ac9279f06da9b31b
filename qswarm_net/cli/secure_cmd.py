"""`qswarm secure init DIR --robots N`: a CA, and for every node of a swarm a certificate,
a key and a complete Zenoh config, with the routers' access control (docs/security.md)."""

from __future__ import annotations

import argparse

from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="secure_command", metavar="ACTION", required=True)
    init = sub.add_parser("init", help="write a secure folder: CA, certificates, keys, configs",
                          description="Write DIR: a CA, and for each node (router or router-1 "
                                      ".. router-K, coordinator, channel, robot-1 .. robot-N, "
                                      "observer) a certificate (CN = the node), a key (mode "
                                      "0600) and a Zenoh config DIR/<node>.json5.")
    init.add_argument("dir", metavar="DIR", help="the folder to write (new, or empty)")
    init.add_argument("--robots", type=int, required=True,
                      help="number of robots: robot-1 .. robot-N get an identity each")
    init.add_argument("--swarm", default="default",
                      help="swarm name the access control is written for (default default)")
    init.add_argument("--routers", type=int, default=1,
                      help="routers meshed over mutual TLS (default 1: `router`; K > 1: "
                           "router-1 .. router-K)")
    init.add_argument("--address", action="append", default=[], metavar="HOST",
                      help="host or IP the routers listen on and are reached at: once for "
                           "all, or once per router (default 127.0.0.1)")
    init.add_argument("--port", type=int, default=7447,
                      help="TLS port of the first router; router-k listens on PORT+k-1 "
                           "(default 7447)")
    init.add_argument("-f", "--force", action="store_true", help="replace DIR if not empty")


def run(args: argparse.Namespace) -> int:
    from qswarm_net.security import init_secure, plan

    layout = plan(robots=args.robots, swarm=args.swarm, routers=args.routers,
                  addresses=args.address, port=args.port)
    path = init_secure(args.dir, layout, force=args.force)
    routers = ", ".join(f"{name} on {endpoint}" for name, endpoint in layout.routers.items())
    print(f"secure swarm {layout.swarm!r} in {path}: {len(layout.nodes())} nodes "
          f"({routers}; coordinator, channel, robot-1 .. robot-{layout.robots}, observer)")
    print(f"start with: qswarm router --secure {args.dir}", flush=True)
    return ExitCode.OK


__all__ = ["add_arguments", "run"]
