"""Gateway identities in a secure folder: a gateway publishes its own partials only, holds
the MAC keys of its site's robots and no other's, and follows their rotation."""

from __future__ import annotations

import json

import pytest

from protocol import gateway_id, keys
from qswarm_net.errors import ConfigError
from qswarm_net.security import (
    SecureFolder,
    forbidden_puts,
    init_secure,
    parse_node,
    plan,
    read_revoked,
    rotate,
)

from testkit import run_qswarm

SWARM = "lab"


@pytest.fixture
def folder(tmp_path) -> SecureFolder:
    return SecureFolder.open(init_secure(tmp_path / "keys", plan(robots=5, swarm=SWARM,
                                                                  gateways=2)))


def _acl(folder: SecureFolder) -> dict:
    return json.loads("".join(line for line in (folder.path / "router.json5").read_text()
                              .splitlines() if not line.startswith("//")))["access_control"]


def _sealed(folder: SecureFolder, node: str, sender: int, key: str) -> bytes:
    return folder.session_config(node).auth.seal(sender, key, b"frame", None)


def test_a_gateway_may_put_its_own_partial_key_alone(folder):
    assert folder.gateways == 2 and parse_node("gateway-1").site == 1
    own = keys.robot_key(SWARM, "quantum", gateway_id(0))
    topics = [own, keys.robot_key(SWARM, "quantum", gateway_id(1)),
              keys.robot_key(SWARM, "quantum", 2), keys.robot_key(SWARM, "status", 2),
              keys.robot_key(SWARM, "quantum", 0), keys.update_key(SWARM, None),
              keys.global_key(SWARM), keys.channel_job_key(SWARM, "gateway-0")]
    assert forbidden_puts(SWARM, "gateway-0", topics) == topics[1:-1]
    policy = next(p for p in _acl(folder)["policies"] if p["id"] == "gateway-0")
    rules = {r["id"]: r for r in _acl(folder)["rules"]}
    assert rules[policy["rules"][1]]["key_exprs"] == [keys.gateway_key(SWARM, 0)]
    everyone = next(p for p in _acl(folder)["policies"] if p["id"] == "everyone")
    assert {"gateway-0", "gateway-1"} <= set(everyone["subjects"])  # it reads the swarm


def test_a_gateway_holds_its_sites_robots_mac_keys_and_no_others(folder):
    gateway = folder.session_config("gateway-0").auth
    coordinator = folder.session_config("coordinator").auth
    assert set(gateway.macs) == {2, 4, gateway_id(0)}  # robot i is in site i mod 2
    for robot in range(1, 6):
        key = keys.robot_key(SWARM, "quantum", robot)
        verdict = gateway.check(key, b"frame", _sealed(folder, f"robot-{robot}", robot, key))
        assert (verdict == "auth_no_key") == (robot % 2 == 1), robot
    partial = keys.robot_key(SWARM, "quantum", gateway_id(0))
    assert coordinator.check(partial, b"frame", _sealed(folder, "gateway-0", gateway_id(0),
                                                        partial))[0] == gateway_id(0)
    other = keys.robot_key(SWARM, "quantum", gateway_id(1))
    with pytest.raises(KeyError):  # no key of site 1's gateway
        gateway.seal(gateway_id(1), other, b"frame", None)
    state = keys.gateway_key(SWARM, 0)  # its queryable's replies are signed by it
    reply = gateway.seal_reply(state, b"{}", b"n" * 16)
    assert coordinator.check_reply(state, b"{}", reply, b"n" * 16) == gateway_id(0)
    assert coordinator.check_reply(keys.gateway_key(SWARM, 1), b"{}", reply,
                                   b"n" * 16) == "auth_bad_tag"


def test_rotation_keeps_the_gateways_copies_of_their_robots_keys(folder):
    before = (folder.path / "gateway-1.tags").read_bytes()
    changed = rotate(folder.path, ["robot-2"], hosts={}, gateways=2, robots_total=5)
    assert changed == ["robot-2", "gateway-0"]
    assert (folder.path / "gateway-1.tags").read_bytes() == before
    key = keys.robot_key(SWARM, "quantum", 2)
    fresh = folder.session_config("gateway-0").auth
    assert fresh.check(key, b"frame", _sealed(folder, "robot-2", 2, key))[0] == 2
    partial = keys.robot_key(SWARM, "quantum", gateway_id(1))
    old = _sealed(folder, "gateway-1", gateway_id(1), partial)
    assert rotate(folder.path, ["gateway-1"], hosts={}, gateways=2,
                  robots_total=5) == ["gateway-1"]
    coordinator = folder.session_config("coordinator").auth
    coordinator.denied(now=True)  # the new signers.json: the gateway's MAC generation
    assert coordinator.check(partial, b"frame", old) == "auth_bad_tag"
    assert coordinator.check(partial, b"frame", _sealed(folder, "gateway-1", gateway_id(1),
                                                        partial))[0] == gateway_id(1)


def test_a_revoked_gateway_loses_its_policy_and_its_partials(folder):
    proc = run_qswarm("secure", "revoke", str(folder.path), "gateway-1")
    assert proc.returncode == 0, proc.stderr
    assert read_revoked(folder.path) == {"gateway-1"}
    assert "gateway-1" not in {p["id"] for p in _acl(folder)["policies"]}
    assert folder.session_config("coordinator").auth.denied() == {gateway_id(1)}


def test_gateways_are_counted_as_a_mission_counts_them(tmp_path):
    for bad in (-1, 4097, True):
        with pytest.raises(ConfigError) as caught:
            plan(robots=4, gateways=bad)
        assert caught.value.field == "gateways"
    proc = run_qswarm("secure", "init", str(tmp_path / "k"), "--robots", "4", "--gateways",
                      "3")
    assert proc.returncode == 0, proc.stderr
    assert "gateway-0 .. gateway-2" in proc.stdout
    assert SecureFolder.open(tmp_path / "k").gateways == 3
