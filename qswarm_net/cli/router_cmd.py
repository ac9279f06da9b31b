"""`qswarm router`: a Zenoh router for swarms, until SIGINT or SIGTERM.

With `--secure DIR` it is the folder's router (or `--as router-K`): TLS only, mutual
authentication and the swarm's access control. Without it, a router that listens beyond
loopback warns once at start: anyone who reaches it can join and speak for any node.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    add_zenoh_arguments(parser)
    add_secure_flags(parser, node="router")


def is_loopback_endpoint(endpoint: str) -> bool:
    """True for an endpoint bound to a loopback address (127.0.0.0/8, ::1, localhost)."""
    rest = endpoint.partition("/")[2].split("#")[0]
    host = rest.rpartition(":")[0].strip("[]") if ":" in rest else rest
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def listen_endpoints(session) -> list[str]:
    """What the router will listen on: its flags, else its config file's."""
    if session.listen or not session.config_file:
        return list(session.listen)
    import zenoh

    try:
        value = zenoh.Config.from_file(session.config_file).get_json("listen/endpoints")
    except zenoh.ZError:
        return []
    value = json.loads(value) if isinstance(value, str) else value
    if isinstance(value, dict):
        value = value.get("router", [])
    return [str(v) for v in value or []]


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._flags import until_signal
    from qswarm_net.cli._secure import session_from_args
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm import run_router
    from qswarm_net.transport import run as run_loop

    session = session_from_args(args, embedded=True, hub=True)
    endpoints = listen_endpoints(session)
    exposed = [e for e in endpoints if not is_loopback_endpoint(e)]
    if exposed and not args.secure:
        print(f"qswarm router: warning: listening on {', '.join(exposed)} without --secure: "
              "any host that reaches it can join the swarm and publish as any node "
              "(docs/security.md)", file=sys.stderr, flush=True)

    def ready(listening: list[str]) -> None:
        mode = " (TLS, access control)" if args.secure else ""
        print(f"router for swarm {session.swarm} listening on "
              f"{', '.join(listening or endpoints)}{mode}", flush=True)

    async def work(stop) -> int:
        await run_router(session, stop, on_ready=ready)
        print("router stopped", flush=True)
        return ExitCode.INTERRUPTED

    return run_loop(until_signal(work))


__all__ = ["add_arguments", "is_loopback_endpoint", "listen_endpoints", "run"]
