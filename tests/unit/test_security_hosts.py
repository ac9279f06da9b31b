"""Host identities and the deny list in a secure folder: a host speaks for its own robots,
any set of them, and a revoked node loses its access control and its frames."""

from __future__ import annotations

import json

import pytest

from protocol import keys
from qswarm_net.errors import ConfigError
from qswarm_net.security import SecureFolder, init_secure, plan, read_revoked, revoke
from qswarm_net.transport import host_signer

from testkit import run_qswarm


def test_a_host_holds_one_certificate_for_any_set_of_robots_and_their_tag_keys(tmp_path):
    layout = plan(robots=6, hosts={"host-1": (5, 1, 3), "host-2": (2, 4, 6)})
    folder = SecureFolder.open(init_secure(tmp_path / "keys", layout))
    assert folder.hosts == {"host-1": (1, 3, 5), "host-2": (2, 4, 6)}
    assert folder.host_for((1, 5)) == "host-1" and folder.host_for((1, 2)) is None
    acl = json.loads("".join(line for line in (folder.path / "router.json5").read_text()
                             .splitlines() if not line.startswith("//")))["access_control"]
    policy = next(p for p in acl["policies"] if p["id"] == "host-1")
    assert {r.rsplit("-", 1)[0] for r in policy["rules"]} == {"robot-1", "robot-3", "robot-5",
                                                               "host-1"}
    channel = next(r for r in acl["rules"] if r["id"] == "host-1-channel")  # its own job key
    assert channel["key_exprs"] == [keys.channel_job_key(folder.swarm, "host-1")]
    auth = folder.session_config("host-1").auth
    job = keys.channel_job_key(folder.swarm, "host-1")  # signed with the host's own key
    assert auth.can_send(None, job) and not auth.can_send(None, keys.channel_job_key(
        folder.swarm, "host-2"))
    status = keys.robot_key(folder.swarm, "status", 3)
    assert auth.can_send(3, status) and not auth.can_send(2, keys.robot_key(
        folder.swarm, "status", 2))
    with pytest.raises(ConfigError, match="ids"):
        folder.session_config("host-1", robots=(1, 2))
    with pytest.raises(ConfigError, match="hosts"):
        plan(robots=6, hosts={"host-1": (7,)})


def test_revoking_a_host_revokes_its_robots_and_rewrites_the_routers_acl(tmp_path):
    folder = SecureFolder.open(init_secure(tmp_path / "keys", plan(robots=4, hosts={
        "host-1": (1, 2), "host-2": (3, 4)})))
    proc = run_qswarm("secure", "revoke", str(folder.path), "host-2")
    assert proc.returncode == 0, proc.stderr
    assert read_revoked(folder.path) == {"host-2", "robot-3", "robot-4"}
    acl = json.loads("".join(line for line in (folder.path / "router.json5").read_text()
                             .splitlines() if not line.startswith("//")))["access_control"]
    assert {p["id"] for p in acl["policies"]}.isdisjoint({"host-2", "robot-3", "robot-4"})
    # the host's own signer (its batches to the channel service) and its robots
    assert folder.session_config("coordinator").auth.denied() == {host_signer(2), 3, 4}
    assert run_qswarm("secure", "revoke", str(folder.path), "observer").returncode == 2
    revoke(folder.path, [], swarm=folder.swarm, robots=4, routers=["router"],
           hosts=folder.hosts)  # nothing new: the list stays
    assert read_revoked(folder.path) == {"host-2", "robot-3", "robot-4"}


def test_rotating_a_host_gives_it_and_its_robots_new_keys_and_no_other_node(tmp_path):
    from qswarm_net.security import common_name

    folder = SecureFolder.open(init_secure(tmp_path / "keys", plan(robots=3, hosts={
        "host-1": (2, 3)})))
    path = folder.path
    before = {p.name: p.read_bytes() for p in path.iterdir() if p.is_file()}
    revoke(path, ["host-1", "robot-2", "robot-3"], swarm=folder.swarm, robots=3,
           routers=["router"], hosts=folder.hosts)  # as `secure revoke DIR host-1`
    proc = run_qswarm("secure", "rotate", str(path), "host-1", "--reinstate")
    assert proc.returncode == 0, proc.stderr
    changed = {p.name for p in path.iterdir() if p.is_file()
               and before.get(p.name) != p.read_bytes()}
    # its certificate, TLS key and tag key; its robots' tag keys (not their certificates);
    # the public keys; the deny list and the routers' access control are as before the
    # host was revoked (reinstated)
    assert changed == {"host-1.crt", "host-1.key", "host-1.tags", "robot-2.tags",
                       "robot-3.tags", "signers.json"}
    assert common_name((path / "host-1.crt").read_bytes()) == "host-1"
    assert read_revoked(path) == set()
    signers = json.loads((path / "signers.json").read_text())
    assert signers["generation"] == {"2": 1, "3": 1}
    # the coordinator derives robot 2's new MAC key; robot 1's is as it was
    coordinator = folder.session_config("coordinator").auth
    status = keys.robot_key(folder.swarm, "status", 2)
    new = folder.session_config("host-1").auth
    sample = b"a status"
    assert coordinator.check(status, sample, new.seal(2, status, sample, None))[0] == 2
    old = json.loads(before["robot-2.tags"])["mac"]
    assert old != json.loads((path / "robot-2.tags").read_text())["mac"]
    proc = run_qswarm("secure", "rotate", str(path), "coordinator")
    assert proc.returncode == 2 and "node" in proc.stderr
