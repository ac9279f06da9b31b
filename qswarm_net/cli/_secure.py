"""`--secure DIR` and `--as NODE`: a command's session as one node of a secure folder
(`qswarm secure init`), in place of the Zenoh flags."""

from __future__ import annotations

import argparse


def add_secure_flags(parser: argparse.ArgumentParser, *, node: str | None) -> None:
    """`--secure DIR`, and `--as NODE` (also `--node NODE`) when the command may act as
    more than one node (`node` is its default; None: the node is fixed by the command).
    `--as` means this on every command (`pub`'s sender id is `--sender`)."""
    group = parser.add_argument_group("security (docs/security.md)")
    group.add_argument("--secure", default=None, metavar="DIR",
                       help="join as a node of the secure folder DIR (`qswarm secure init`): "
                            "its own certificate and Zenoh config, TLS to the routers only")
    if node is not None:
        group.add_argument("--as", "--node", dest="as_node", default=node, metavar="NODE",
                           help=f"the node to act as with --secure (default {node}): "
                                "coordinator, robot-ID or observer")


def secure_folder(args: argparse.Namespace):  # -> SecureFolder | None
    """The folder of `--secure`, or None; ConfigError names a flag given with it that it
    replaces (`-c`, `-m`)."""
    if not getattr(args, "secure", None):
        return None
    from qswarm_net.errors import ConfigError
    from qswarm_net.security import SecureFolder

    for flag, dest in (("config", "config"), ("mode", "mode")):
        if getattr(args, dest, None):
            raise ConfigError(flag, f"--{flag} and --secure exclude each other: the node's "
                                    "config in the secure folder is its Zenoh config")
    return SecureFolder.open(args.secure)


def check_secure_link(args: argparse.Namespace, link) -> None:
    """With `--secure`, ConfigError("link") for a link whose frames have no room beside a
    signature's auth block (`transport.require_room`): before any process or session."""
    if getattr(args, "secure", None) and not link.is_ideal:
        from qswarm_net.transport import require_room

        require_room(link.name, link.max_payload_bytes)


def check_secure_gateways(args: argparse.Namespace, gateways: int) -> None:
    """With `--secure`, ConfigError("gateways") unless a mission of `gateways` sites (> 0)
    has the folder's gateways: each holds the MAC keys of its site's robots, robot i in
    site i mod K, so the folder's K must be the mission's."""
    folder = secure_folder(args)
    if folder is None or not gateways or folder.gateways == gateways:
        return
    from qswarm_net.errors import ConfigError

    raise ConfigError("gateways", f"the mission has {gateways} gateways, {folder.path} "
                                  f"{folder.gateways} (make it with `qswarm secure init "
                                  f"--gateways {gateways}`)")


def session_from_args(args: argparse.Namespace, *, embedded: bool, node: str | None = None,
                      hub: bool = False):
    """The SessionConfig of a command: `--secure` as `node` (or `--as`), else the Zenoh
    flags and the environment (`config_from_args`, `hub` as there). With --secure, `-e`
    replaces the routers the node's config names, and `-l` a router's endpoint."""
    import dataclasses

    from qswarm_net.transport import config_from_args

    folder = secure_folder(args)
    if folder is None:
        return config_from_args(args, embedded=embedded, hub=hub)
    name = node or getattr(args, "as_node", None) or "observer"
    config = folder.session_config(name, swarm=getattr(args, "swarm", None))
    listen = tuple(getattr(args, "listen", ()) or ())
    if not listen and name in folder.routers:
        listen = (folder.routers[name],)
    return dataclasses.replace(config, connect=tuple(getattr(args, "connect", ()) or ()),
                               listen=listen)


__all__ = ["add_secure_flags", "check_secure_gateways", "check_secure_link", "secure_folder",
           "session_from_args"]
