"""A real router with real TLS and access control, certificates made at test time: who
may connect, and what each identity may say (docs/security.md)."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest
import zenoh

from protocol import gateway_id, keys
from qswarm_net.security import SecureFolder, init_secure, plan
from qswarm_net.testing import free_endpoint

from testkit import Collector, put_matched

SWARM = "sec"
WAIT_S = 5.0


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> SecureFolder:
    port = int(free_endpoint().rsplit(":", 1)[1])
    path = init_secure(tmp_path_factory.mktemp("tls") / "swarm",
                       plan(robots=3, swarm=SWARM, port=port, gateways=2))
    return SecureFolder.open(path)


@pytest.fixture(scope="module")
def router(folder) -> Iterator[zenoh.Session]:
    session = zenoh.open(folder.session_config("router").to_zenoh())
    try:
        yield session
    finally:
        session.close()


@pytest.fixture
def open_node(folder, router):
    opened: list[zenoh.Session] = []

    def open_as(node: str) -> zenoh.Session:
        session = zenoh.open(folder.session_config(node).to_zenoh())
        opened.append(session)
        return session

    yield open_as
    for session in reversed(opened):
        session.close()


def _client(endpoint: str, **tls: str) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    for key, value in tls.items():
        conf.insert_json5(f"transport/link/tls/{key}", json.dumps(value))
    if tls:
        conf.insert_json5("transport/link/tls/enable_mtls", "true")
    return conf


def _heard(session: zenoh.Session) -> Collector:
    """The keys a subscriber of `qswarm/<swarm>/**` on `session` receives."""
    inbox = Collector(keep=lambda sample: str(sample.key_expr))
    inbox.sub = session.declare_subscriber(keys.swarm_pattern(SWARM), inbox)
    return inbox


def eventually(probe, what: str):
    """`probe()`'s first truthy value, asked again until WAIT_S (declarations take a moment
    to reach the router)."""
    import time

    deadline = time.monotonic() + WAIT_S
    while True:
        value = probe()
        if value:
            return value
        assert time.monotonic() < deadline, f"no {what} within {WAIT_S} s"
        time.sleep(0.02)


def _replies(session: zenoh.Session, key: str) -> list[bytes]:
    return [r.ok.payload.to_bytes() for r in session.get(key, timeout=1.0) if r.ok is not None]


def _alive(session: zenoh.Session) -> list[str]:
    replies = session.liveliness().get(keys.alive_pattern(SWARM), timeout=2.0)
    return sorted(str(r.ok.key_expr) for r in replies if r.ok is not None)


def test_a_plain_tcp_client_cannot_connect(folder, router):
    endpoint = folder.routers["router"].replace("tls/", "tcp/")
    with pytest.raises(zenoh.ZError):
        zenoh.open(_client(endpoint))


def test_a_tls_client_without_a_certificate_or_with_another_cas_is_refused(
        folder, router, tmp_path):
    endpoint = folder.routers["router"]
    ca = str(folder.path / "ca.crt")
    with pytest.raises(zenoh.ZError):
        zenoh.open(_client(endpoint, root_ca_certificate=ca))
    other = init_secure(tmp_path / "other", plan(robots=2, swarm=SWARM))
    with pytest.raises(zenoh.ZError):  # trusts our router, but its own CA signed its cert
        zenoh.open(_client(endpoint, root_ca_certificate=ca,
                           connect_certificate=str(other / f"{keys.robot_name(2)}.crt"),
                           connect_private_key=str(other / f"{keys.robot_name(2)}.key")))
    # the same client with this folder's certificate connects: the refusals were the CA's
    ok = zenoh.open(_client(endpoint, root_ca_certificate=ca,
                            connect_certificate=str(folder.path / f"{keys.robot_name(2)}.crt"),
                            connect_private_key=str(folder.path / f"{keys.robot_name(2)}.key")))
    ok.close()


def test_a_robot_says_only_what_its_own_keys_allow(open_node):
    coordinator = open_node("coordinator")
    inbox = _heard(coordinator)
    robot = open_node(keys.robot_name(2))
    forged = [keys.update_key(SWARM, None), keys.update_key(SWARM, 2),
              keys.robot_key(SWARM, "quantum", 3), keys.global_key(SWARM),
              keys.robot_key(SWARM, "quantum", 0), keys.robot_key(SWARM, "status", 3)]
    for key in forged:
        put_matched(robot, key, b"forged")
    # after the forgeries, on the same link
    put_matched(robot, keys.robot_key(SWARM, "quantum", 2), b"own")
    inbox.block_until(lambda heard: keys.robot_key(SWARM, "quantum", 2) in heard, WAIT_S)
    assert inbox.items == [keys.robot_key(SWARM, "quantum", 2)]
    fake = robot.liveliness().declare_token(keys.alive_robot_key(SWARM, 3))
    own = robot.liveliness().declare_token(keys.alive_robot_key(SWARM, 2))
    try:  # the forged token went first on the same link: it would be there by now
        alive = eventually(lambda: _alive(coordinator), "token")
        assert alive == [keys.alive_robot_key(SWARM, 2)]
    finally:
        fake.undeclare()
        own.undeclare()


def test_only_the_coordinator_serves_its_state_and_commands_the_robots(open_node):
    robot = open_node(keys.robot_name(1))
    inbox = _heard(robot)
    impostor = open_node(keys.robot_name(2))
    key = keys.state_key(SWARM)
    fake = impostor.declare_queryable(key, lambda q: q.reply(key, b"fake"))
    coordinator = open_node("coordinator")  # declared after the impostor's
    real = coordinator.declare_queryable(key, lambda q: q.reply(key, b"real"))
    assert eventually(lambda: _replies(robot, key), "reply") == [b"real"]
    assert _replies(robot, key) == [b"real"]
    real.undeclare()
    fake.undeclare()
    put_matched(coordinator, keys.update_key(SWARM, None), b"u")
    put_matched(coordinator, keys.global_key(SWARM), b"g")
    inbox.block_until(lambda heard: keys.global_key(SWARM) in heard, WAIT_S)
    assert inbox.items == [keys.update_key(SWARM, None), keys.global_key(SWARM)]


def test_an_observer_can_watch_but_not_publish(open_node):
    robot = open_node(keys.robot_name(3))
    observer = open_node("observer")
    inbox = _heard(robot)
    watching = _heard(observer)
    for key in (keys.global_key(SWARM), keys.update_key(SWARM, None),
                keys.robot_key(SWARM, "quantum", 0), keys.robot_key(SWARM, "status", 3)):
        put_matched(observer, key, b"observer")
    token = observer.liveliness().declare_token(keys.alive_coordinator_key(SWARM))
    # a query the observer may send, on the link its puts took: when the robot answers it,
    # any put the router had let through would already have reached the robot
    host = keys.host_key(SWARM, keys.robot_name(3))
    queryable = robot.declare_queryable(host, lambda q: q.reply(host, b"reports"))
    assert eventually(lambda: _replies(observer, host), "reply") == [b"reports"]
    queryable.undeclare()
    assert inbox.items == []
    assert keys.alive_coordinator_key(SWARM) not in _alive(robot)
    token.undeclare()
    put_matched(robot, keys.robot_key(SWARM, "quantum", 3), b"robot")
    # the observer hears the robot
    watching.block_until(lambda heard: keys.robot_key(SWARM, "quantum", 3) in heard, WAIT_S)


def test_a_gateway_puts_its_own_sites_partials_and_serves_its_own_state_alone(open_node):
    coordinator = open_node("coordinator")
    inbox = _heard(coordinator)
    gateway = open_node("gateway-0")
    own = keys.robot_key(SWARM, "quantum", gateway_id(0))
    forged = [keys.robot_key(SWARM, "quantum", gateway_id(1)),  # another site's partial
              keys.robot_key(SWARM, "quantum", 2), keys.robot_key(SWARM, "status", 2),
              keys.robot_key(SWARM, "quantum", 0), keys.update_key(SWARM, None),
              keys.global_key(SWARM)]  # its robots' reports, the coordinator's frames
    for key in forged:
        put_matched(gateway, key, b"forged")
    put_matched(gateway, own, b"partial")  # after the forgeries, on the same link
    inbox.block_until(lambda heard: own in heard, WAIT_S)
    assert inbox.items == [own]
    other = keys.gateway_key(SWARM, 1)
    fake = gateway.declare_queryable(other, lambda q: q.reply(other, b"fake"))
    mine = keys.gateway_key(SWARM, 0)
    real = gateway.declare_queryable(mine, lambda q: q.reply(mine, b"state"))
    assert eventually(lambda: _replies(coordinator, mine), "reply") == [b"state"]
    assert _replies(coordinator, other) == []  # declared first on the same link: refused
    real.undeclare()
    fake.undeclare()


def test_two_routers_mesh_over_mutual_tls_and_both_apply_the_rules(tmp_path):
    port = int(free_endpoint().rsplit(":", 1)[1])
    mesh = SecureFolder.open(init_secure(tmp_path / "mesh", plan(robots=2, swarm=SWARM,
                                                                  routers=2, port=port)))
    first = zenoh.open(mesh.session_config("router-1").to_zenoh())
    second = zenoh.open(mesh.session_config("router-2").to_zenoh())  # connects to router-1
    coordinator = zenoh.open(mesh.session_config("coordinator").to_zenoh())  # on router-1
    robot = zenoh.open(mesh.session_config(keys.robot_name(2)).to_zenoh())  # prefers router-2
    try:
        inbox = _heard(coordinator)
        put_matched(robot, keys.update_key(SWARM, None), b"forged")
        put_matched(robot, keys.robot_key(SWARM, "quantum", 2), b"own")
        # across the mesh
        inbox.block_until(lambda heard: keys.robot_key(SWARM, "quantum", 2) in heard, WAIT_S)
        assert inbox.items == [keys.robot_key(SWARM, "quantum", 2)]
        assert str(second.zid()) in {str(z) for z in robot.info.routers_zid()}
    finally:
        for session in (robot, coordinator, second, first):
            session.close()
