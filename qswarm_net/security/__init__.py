"""A secure swarm: a CA, a certificate and a Zenoh config per node, and the routers'
access control by certificate common name (docs/security.md)."""

from qswarm_net.security._acl import access_control, allowed_puts, forbidden_puts
from qswarm_net.security._certs import CertificateAuthority, Issued, common_name
from qswarm_net.security._folder import SecureLayout, init_secure, plan
from qswarm_net.security._load import SecureFolder
from qswarm_net.security._names import (
    Node,
    gateway_name,
    gateway_robots,
    host_names,
    parse_node,
    robot_name,
    router_names,
)
from qswarm_net.security._rotate import rotate
from qswarm_net.security._tags import frame_auth, read_revoked, revoke

__all__ = [
    "CertificateAuthority",
    "Issued",
    "Node",
    "SecureFolder",
    "SecureLayout",
    "access_control",
    "allowed_puts",
    "common_name",
    "forbidden_puts",
    "frame_auth",
    "gateway_name",
    "gateway_robots",
    "host_names",
    "init_secure",
    "parse_node",
    "plan",
    "read_revoked",
    "revoke",
    "robot_name",
    "rotate",
    "router_names",
]
