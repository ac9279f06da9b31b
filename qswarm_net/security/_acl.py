"""The routers' access control: which node may send which Zenoh message on which key.

Zenoh's `access_control` filters every message a router receives (`ingress`) from a
session and sends to it (`egress`); subjects are matched by the common name of the
session's TLS certificate. Default deny. What a node may *say* is decided at ingress:

- coordinator: put on `global`, `update/**` and `<family>/0`; the token
  `alive/coordinator`; declare_queryable and reply on `coordinator/state`,
  `coordinator/mission` and `coordinator/start`;
- robot-<id>: put on `<family>/<id>` for the robot families (never `update/**`); the token
  `alive/robot/<id>`; declare_queryable and reply on `host/robot-<id>`;
- channel (the shared radio channel's service): put on `qswarm-channel/<swarm>/grant/**`;
  declare_queryable and reply on `qswarm-channel/<swarm>/info`;
- robot-<id> and the coordinator also submit frames to it, on
  `qswarm-channel/<swarm>/job/robot-<id>` and `.../job/coordinator` (the service itself
  refuses a job for another node than the client's);
- host-<k> (one process of many robots, one session): whatever each of its robots may, for
  its robots alone (any set of ids), declare_queryable and reply on `host/host-<k>`, and
  put its robots' frames to the channel service on `qswarm-channel/<swarm>/job/host-<k>`
  (the service takes from it jobs for the host's own robots only);
- gateway-<site> (gateway mode: the sums of site `site`'s reports): put its PartialDensity
  on `quantum/<gateway_id(site)>` alone (never a robot's key, the coordinator's or another
  site's), declare_queryable and reply on `gateway/<site>`, and put its frames to the
  channel service on `qswarm-channel/<swarm>/job/gateway-<site>`;
- observer: nothing.

Every role may subscribe, query and watch liveliness (declare_subscriber, query,
declare_liveliness_subscriber, liveliness_query) under `qswarm/<swarm>/**` and
`qswarm-channel/<swarm>/**`, and receive (egress) anything there. Routers trust one another
on every key.
"""

from __future__ import annotations

from protocol import Family, gateway_id, keys
from qswarm_net.security._names import (
    CHANNEL,
    COORDINATOR,
    GATEWAY,
    OBSERVER,
    gateway_name,
    robot_name,
)

MESSAGES = ("put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
            "liveliness_token", "liveliness_query", "declare_liveliness_subscriber")
READ_MESSAGES = ("declare_subscriber", "query", "declare_liveliness_subscriber",
                 "liveliness_query")
ROBOT_FAMILIES = tuple(f.value for f in Family if f not in (Family.UPDATE, Family.GLOBAL))
"""The families a robot publishes on `qswarm/<swarm>/<family>/<id>`."""


def _rule(rule_id: str, messages: tuple[str, ...], flows: tuple[str, ...],
          key_exprs: list[str]) -> dict:
    return {"id": rule_id, "messages": list(messages), "flows": list(flows),
            "permission": "allow", "key_exprs": key_exprs}


def robot_put_keys(swarm: str, robot_id: int) -> list[str]:
    """The keys robot `robot_id` may publish on: its own `<family>/<id>` keys, and its
    frames for the shared channel."""
    return [*(keys.robot_key(swarm, family, robot_id) for family in ROBOT_FAMILIES),
            keys.channel_job_key(swarm, robot_name(robot_id))]


def coordinator_put_keys(swarm: str) -> list[str]:
    """The keys the coordinator may publish on: mission control, updates, and its own
    sender-0 keys (RoundSummary on quantum/0, task announcements, role assignments), and
    its frames for the shared channel."""
    return [keys.global_key(swarm), keys.update_pattern(swarm),
            *(keys.robot_key(swarm, family, 0) for family in ROBOT_FAMILIES),
            keys.channel_job_key(swarm, COORDINATOR)]


def gateway_put_keys(swarm: str, site: int) -> list[str]:
    """The keys site `site`'s gateway may publish on: its partials, on its own sender key
    (`quantum/<gateway_id(site)>`), and its frames for the shared channel."""
    return [keys.robot_key(swarm, Family.QUANTUM, gateway_id(site)),
            keys.channel_job_key(swarm, gateway_name(site))]


def channel_put_keys(swarm: str) -> list[str]:
    """The keys the channel service may publish on: its answers to every client."""
    return [keys.channel_grant_pattern(swarm)]


def access_control(swarm: str, *, robots: int, routers: list[str],
                   hosts: dict[str, tuple[int, ...]] | None = None, gateways: int = 0,
                   revoked: frozenset[str] = frozenset()) -> dict:
    """The `access_control` section of a router's config for a swarm of robots 1..`robots`,
    the `hosts` (name -> the robot ids it may speak for: any set) and the gateways of sites
    0..`gateways` - 1; the `revoked` nodes (the deny list) get no policy at all, and a host
    none for its revoked robots."""
    everything = [keys.swarm_pattern(swarm), keys.channel_pattern(swarm)]
    coordinator_services = [keys.state_key(swarm), keys.mission_key(swarm),
                            keys.mission_start_key(swarm)]
    rules = [
        _rule("mesh", MESSAGES, ("ingress", "egress"), ["**"]),
        _rule("read", READ_MESSAGES, ("ingress",), everything),
        _rule("deliver", MESSAGES, ("egress",), everything),
        _rule("channel-put", ("put",), ("ingress",), channel_put_keys(swarm)),
        _rule("channel-serve", ("declare_queryable", "reply"), ("ingress",),
              [keys.channel_info_key(swarm)]),
        _rule("coordinator-put", ("put",), ("ingress",), coordinator_put_keys(swarm)),
        _rule("coordinator-token", ("liveliness_token",), ("ingress",),
              [keys.alive_coordinator_key(swarm)]),
        _rule("coordinator-serve", ("declare_queryable", "reply"), ("ingress",),
              coordinator_services),
    ]
    subjects = [
        {"id": "routers", "cert_common_names": list(routers)},
        {"id": COORDINATOR, "cert_common_names": [COORDINATOR]},
        {"id": CHANNEL, "cert_common_names": [CHANNEL]},
        {"id": OBSERVER, "cert_common_names": [OBSERVER]},
    ]
    policies = [
        {"id": "routers", "rules": ["mesh"], "subjects": ["routers"]},
        {"id": "everyone", "rules": ["read", "deliver"],
         "subjects": [n for n in (COORDINATOR, CHANNEL, OBSERVER,
                                  *(robot_name(i) for i in range(1, robots + 1)))
                      if n not in revoked]},
        {"id": COORDINATOR, "rules": ["coordinator-put", "coordinator-token",
                                      "coordinator-serve"], "subjects": [COORDINATOR]},
        {"id": CHANNEL, "rules": ["channel-put", "channel-serve"], "subjects": [CHANNEL]},
    ]
    for robot_id in range(1, robots + 1):
        name = robot_name(robot_id)
        rules += [
            _rule(f"{name}-put", ("put",), ("ingress",), robot_put_keys(swarm, robot_id)),
            _rule(f"{name}-token", ("liveliness_token",), ("ingress",),
                  [keys.alive_robot_key(swarm, robot_id)]),
            _rule(f"{name}-serve", ("declare_queryable", "reply"), ("ingress",),
                  [keys.host_key(swarm, name)]),
        ]
        if name in revoked:
            continue
        subjects.append({"id": name, "cert_common_names": [name]})
        policies.append({"id": name, "rules": [f"{name}-put", f"{name}-token", f"{name}-serve"],
                         "subjects": [name]})
    for host, ids in (hosts or {}).items():
        if host in revoked:
            continue
        rules += [
            _rule(f"{host}-serve", ("declare_queryable", "reply"), ("ingress",),
                  [keys.host_key(swarm, host)]),
            _rule(f"{host}-channel", ("put",), ("ingress",),
                  [keys.channel_job_key(swarm, host)]),
        ]
        subjects.append({"id": host, "cert_common_names": [host]})
        policies[1]["subjects"].append(host)
        own = [f"{robot_name(i)}-{what}" for i in ids if robot_name(i) not in revoked
               for what in ("put", "token", "serve")]
        policies.append({"id": host, "rules": [*own, f"{host}-serve", f"{host}-channel"],
                         "subjects": [host]})
    for site in range(gateways):
        name = gateway_name(site)
        rules += [
            _rule(f"{name}-put", ("put",), ("ingress",), gateway_put_keys(swarm, site)),
            _rule(f"{name}-serve", ("declare_queryable", "reply"), ("ingress",),
                  [keys.gateway_key(swarm, site)]),
        ]
        if name in revoked:
            continue
        subjects.append({"id": name, "cert_common_names": [name]})
        policies[1]["subjects"].append(name)
        policies.append({"id": name, "rules": [f"{name}-put", f"{name}-serve"],
                         "subjects": [name]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}


def allowed_puts(swarm: str, node: str) -> list[str]:
    """The key expressions `node` may publish on (for `replay` to check before it starts)."""
    from qswarm_net.security._names import parse_node

    parsed = parse_node(node)
    if parsed.role == COORDINATOR:
        return coordinator_put_keys(swarm)
    if parsed.role == CHANNEL:
        return channel_put_keys(swarm)
    if parsed.role == "robot":
        assert parsed.robot_id is not None
        return robot_put_keys(swarm, parsed.robot_id)
    if parsed.role == GATEWAY:
        assert parsed.site is not None
        return gateway_put_keys(swarm, parsed.site)
    return []


def forbidden_puts(swarm: str, node: str, topics: list[str]) -> list[str]:
    """The `topics` (keys) that `node` may not publish on: what the routers would drop."""
    import zenoh

    allowed = [zenoh.KeyExpr(k) for k in allowed_puts(swarm, node)]
    return [t for t in topics if not any(a.includes(zenoh.KeyExpr(t)) for a in allowed)]
