"""The Zenoh JSON5 configs of a secure swarm's nodes: routers listen on TLS only, with
mutual authentication and access control; every other node is a TLS client of the routers,
with scouting off, so that it reaches no node but a router."""

from __future__ import annotations

ROUTER_SESSIONS = 10_000
"""Sessions and pending handshakes a router accepts (as `qswarm router`: shared memory off,
whose bookkeeping would cap a router at about 350 sessions)."""

_NO_SCOUTING = {"multicast": {"enabled": False}, "gossip": {"enabled": False}}


def _tls(ca: str, cert: str, key: str, *, listen: bool) -> dict:
    """TLS with both ends authenticated: a client sends its certificate only when
    `enable_mtls` is set on its side too."""
    tls = {"root_ca_certificate": ca, "connect_private_key": key,
           "connect_certificate": cert, "enable_mtls": True, "verify_name_on_connect": True}
    if listen:
        tls |= {"listen_private_key": key, "listen_certificate": cert}
    return tls


def client_config(*, ca: str, cert: str, key: str, connect: list[str]) -> dict:
    """A node's config: a client of the routers at `connect`, over mutually
    authenticated TLS. Paths are the PEM files of the CA, the node's certificate and key."""
    return {
        "mode": "client",
        "connect": {"endpoints": connect},
        "listen": {"endpoints": []},
        "scouting": _NO_SCOUTING,
        "transport": {
            "shared_memory": {"enabled": False},
            "link": {"protocols": ["tls"], "tls": _tls(ca, cert, key, listen=False)},
        },
    }


def router_config(*, ca: str, cert: str, key: str, listen: str, connect: list[str],
                  access_control: dict) -> dict:
    """A router's config: listens on `listen` (a tls/ endpoint) only, connects to the
    routers before it in the mesh (`connect`), and applies `access_control`."""
    return {
        "mode": "router",
        "listen": {"endpoints": [listen]},
        "connect": {"endpoints": connect},
        "scouting": _NO_SCOUTING,
        "transport": {
            "unicast": {"max_sessions": ROUTER_SESSIONS, "accept_pending": ROUTER_SESSIONS},
            "shared_memory": {"enabled": False},
            "link": {"protocols": ["tls"], "tls": _tls(ca, cert, key, listen=True)},
        },
        "access_control": access_control,
    }
