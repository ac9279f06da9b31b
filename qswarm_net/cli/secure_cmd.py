"""`qswarm secure init DIR --robots N`: a CA, and for every node of a swarm a certificate,
a key, its frame-tag keys and a complete Zenoh config, with the routers' access control;
`qswarm secure revoke DIR NODE...`: the deny list; `qswarm secure rotate DIR NODE...`: new
keys for some robots or hosts, the rest of the swarm untouched (docs/security.md)."""

from __future__ import annotations

import argparse

from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="secure_command", metavar="ACTION", required=True)
    init = sub.add_parser("init", help="write a secure folder: CA, certificates, keys, configs",
                          description="Write DIR: a CA, and for each node (router or router-1 "
                                      ".. router-K, coordinator, channel, robot-1 .. robot-N, "
                                      "hosts, gateways, observer) a certificate (CN = the "
                                      "node), a key (mode 0600) and a Zenoh config "
                                      "DIR/<node>.json5.")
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
    init.add_argument("--hosts", type=int, default=0, metavar="P",
                      help="hosts host-1 .. host-P: processes of many robots, one certificate "
                           "and session each, robots 1..N dealt into P contiguous blocks as "
                           "`launch --processes P` deals them (default 0: none)")
    init.add_argument("--host", action="append", default=[], metavar="host-K=IDS",
                      help="a host and the robots it speaks for, any set (e.g. "
                           "host-3=1-10,40,77); may repeat")
    init.add_argument("--gateways", type=int, default=0, metavar="K",
                      help="gateway mode's sites: gateway-0 .. gateway-<K-1> get an identity "
                           "each, holding the MAC keys of their site's robots (robot i is in "
                           "site i mod K, as `launch --gateways K`; default 0: none)")
    init.add_argument("-f", "--force", action="store_true", help="replace DIR if not empty")
    revoke = sub.add_parser("revoke", help="put nodes on the secure folder's deny list",
                            description="Put NODE (robot-ID, host-K: with its robots, or "
                                        "coordinator) on DIR's deny list: coordinator, hosts "
                                        "and robots refuse its frames from the next round "
                                        "without a restart; the routers' access control is "
                                        "rewritten without it, in force when they restart.")
    revoke.add_argument("dir", metavar="DIR", help="the secure folder")
    revoke.add_argument("nodes", nargs="+", metavar="NODE", help="the nodes to revoke")
    rotate = sub.add_parser("rotate", help="new keys for some robots, hosts or gateways of a "
                                           "secure folder",
                            description="Give NODE (robot-ID, gateway-S, or host-K: with its "
                                        "robots' tag keys) a new certificate, TLS key and "
                                        "frame-tag keys, signed by DIR's CA; every other node "
                                        "keeps its keys (a gateway's copy of its site's robots' "
                                        "MAC keys is written again). Running processes take "
                                        "the new public keys within a second and refuse frames "
                                        "made with the old ones; restart the rotated node "
                                        "(and its site's gateway) with its new files. Needs "
                                        "DIR's ca.key and coordinator.tags.")
    rotate.add_argument("dir", metavar="DIR", help="the secure folder")
    rotate.add_argument("nodes", nargs="+", metavar="NODE", help="the nodes to rotate")
    rotate.add_argument("--reinstate", action="store_true",
                        help="also take the nodes (a host: with its robots) off the deny list "
                             "(`secure revoke`): a revoked node back with its new keys")


def _hosts(args: argparse.Namespace) -> dict[str, tuple[int, ...]]:
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import parse_ids, split_ids

    hosts: dict[str, tuple[int, ...]] = {}
    if args.hosts:
        for k, ids in enumerate(split_ids(args.robots, args.hosts), start=1):
            hosts[f"host-{k}"] = ids
    for item in args.host:
        name, sep, spec = item.partition("=")
        if not sep:
            raise ConfigError("host", f"{item!r} is not host-K=IDS")
        hosts[name] = parse_ids(spec, field="host")
    return hosts


def _revoke(args: argparse.Namespace) -> int:
    from qswarm_net.errors import ConfigError
    from qswarm_net.security import SecureFolder, revoke

    folder = SecureFolder.open(args.dir)
    names: list[str] = []
    for name in args.nodes:
        node = folder.node(name)
        if node.role not in ("robot", "host", "gateway", "coordinator"):
            raise ConfigError("node", f"{name!r}: only robot-ID, host-K, gateway-S or the "
                                      "coordinator can be revoked")
        names.append(name)
        names += [f"robot-{i}" for i in folder.hosts.get(name, ())]  # a host holds their keys
    denied = revoke(folder.path, names, swarm=folder.swarm, robots=folder.robots,
                    routers=list(folder.routers), hosts=folder.hosts,
                    gateways=folder.gateways)
    print(f"revoked in {folder.path}: {len(denied)} node(s) on the deny list; routers enforce "
          "it when they restart", flush=True)
    return ExitCode.OK


def _rotate(args: argparse.Namespace) -> int:
    from qswarm_net.security import SecureFolder, revoke, rotate

    folder = SecureFolder.open(args.dir)
    for name in args.nodes:
        folder.node(name)  # a node the folder has
    rotated = rotate(folder.path, args.nodes, hosts=folder.hosts, gateways=folder.gateways,
                     robots_total=folder.robots)
    print(f"rotated in {folder.path}: new keys for {', '.join(rotated)}; copy their files "
          f"and signers.json to their hosts, and restart the rotated nodes", flush=True)
    if args.reinstate:
        denied = revoke(folder.path, rotated, swarm=folder.swarm, robots=folder.robots,
                        routers=list(folder.routers), hosts=folder.hosts,
                        gateways=folder.gateways, reinstate=True)
        print(f"reinstated: {len(denied)} node(s) left on the deny list; routers admit the "
              "reinstated nodes when they restart", flush=True)
    return ExitCode.OK


def run(args: argparse.Namespace) -> int:
    from qswarm_net.security import init_secure, plan

    if args.secure_command == "revoke":
        return _revoke(args)
    if args.secure_command == "rotate":
        return _rotate(args)
    layout = plan(robots=args.robots, swarm=args.swarm, routers=args.routers,
                  addresses=args.address, port=args.port, hosts=_hosts(args),
                  gateways=args.gateways)
    path = init_secure(args.dir, layout, force=args.force)
    routers = ", ".join(f"{name} on {endpoint}" for name, endpoint in layout.routers.items())
    hosts = "".join(f", {name}" for name in layout.hosts)
    if layout.gateways:
        hosts += f", gateway-0 .. gateway-{layout.gateways - 1}"
    print(f"secure swarm {layout.swarm!r} in {path}: {len(layout.nodes())} nodes "
          f"({routers}; coordinator, channel, robot-1 .. robot-{layout.robots}{hosts}, "
          "observer)")
    print(f"start with: qswarm router --secure {args.dir}", flush=True)
    return ExitCode.OK


__all__ = ["add_arguments", "run"]
