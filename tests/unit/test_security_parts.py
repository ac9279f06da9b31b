"""The secure folder without a network: certificates, keys, configs and access rules."""

from __future__ import annotations

import json
import stat

import pytest

from protocol import keys
from qswarm_net.errors import ConfigError
from qswarm_net.security import (
    SecureFolder,
    access_control,
    allowed_puts,
    common_name,
    forbidden_puts,
    init_secure,
    parse_node,
    plan,
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("sec") / "swarm"
    return SecureFolder.open(init_secure(path, plan(robots=3, swarm="lab", routers=2,
                                                    port=17_000)))


def _json5(path) -> dict:
    text = path.read_text()
    return json.loads(text[text.index("\n") + 1:])  # after the comment line


def test_every_node_has_a_certificate_a_private_key_and_a_config(folder):
    import zenoh

    nodes = ["router-1", "router-2", "coordinator", "robot-1", "robot-2", "robot-3", "observer"]
    for node in nodes:
        assert common_name((folder.path / f"{node}.crt").read_bytes()) == node
        mode = stat.S_IMODE((folder.path / f"{node}.key").stat().st_mode)
        assert mode == 0o600, node
        zenoh.Config.from_file(str(folder.path / f"{node}.json5"))  # usable as it is
    assert stat.S_IMODE((folder.path / "ca.key").stat().st_mode) == 0o600
    assert not (folder.path / "robot-4.json5").exists()
    assert folder.swarm == "lab" and folder.robots == 3
    assert folder.routers == {"router-1": "tls/127.0.0.1:17000",
                              "router-2": "tls/127.0.0.1:17001"}


def test_nodes_are_tls_clients_with_scouting_off_and_routers_listen_on_tls_only(folder):
    robot = _json5(folder.path / "robot-2.json5")
    assert robot["mode"] == "client"
    assert robot["scouting"] == {"multicast": {"enabled": False}, "gossip": {"enabled": False}}
    assert robot["connect"]["endpoints"] == ["tls/127.0.0.1:17001", "tls/127.0.0.1:17000"]
    link = robot["transport"]["link"]
    assert link["protocols"] == ["tls"]
    assert link["tls"]["enable_mtls"] and link["tls"]["verify_name_on_connect"]
    assert link["tls"]["connect_certificate"].endswith("robot-2.crt")
    router = _json5(folder.path / "router-2.json5")
    assert router["mode"] == "router"
    assert router["listen"]["endpoints"] == ["tls/127.0.0.1:17001"]
    assert router["connect"]["endpoints"] == ["tls/127.0.0.1:17000"]  # the mesh
    assert router["transport"]["link"]["protocols"] == ["tls"]
    assert router["access_control"]["default_permission"] == "deny"


def test_the_session_config_points_at_the_folder_and_takes_the_nodes_mode(folder):
    config = folder.session_config("robot-3")
    assert config.mode == "client" and config.swarm == "lab"
    zconf = config.to_zenoh()
    tls = json.loads(zconf.get_json("transport/link/tls"))
    assert tls["connect_private_key"] == str(folder.path / "robot-3.key")
    assert folder.session_config("router-1").mode == "router"
    with pytest.raises(ConfigError, match="robot-4"):
        folder.session_config("robot-4")
    with pytest.raises(ConfigError, match="swarm"):
        folder.session_config("robot-1", swarm="other")


def _policy_rules(acl: dict, subject: str) -> list[dict]:
    rules = {r["id"]: r for r in acl["rules"]}
    return [rules[rid] for p in acl["policies"] if subject in p["subjects"] for rid in p["rules"]]


def test_a_robot_may_publish_only_its_own_keys_and_hold_only_its_own_token():
    acl = access_control("lab", robots=3, routers=["router"])
    rules = _policy_rules(acl, "robot-2")
    puts = [k for r in rules if "put" in r["messages"] and "ingress" in r["flows"]
            for k in r["key_exprs"]]
    assert sorted(puts) == sorted([*(keys.robot_key("lab", f, 2) for f in
                                     ("status", "localization", "task", "motion", "info",
                                      "roles", "quantum")),
                                   keys.channel_job_key("lab", keys.robot_name(2))])
    tokens = [k for r in rules if "liveliness_token" in r["messages"] for k in r["key_exprs"]
              if "ingress" in r["flows"]]
    assert tokens == [keys.alive_robot_key("lab", 2)]
    observer = _policy_rules(acl, "observer")
    assert not [r for r in observer if "put" in r["messages"] and "ingress" in r["flows"]]
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]}["robot-3"] == ["robot-3"]


def test_the_channel_service_may_answer_every_client_and_nothing_else():
    acl = access_control("lab", robots=3, routers=["router"])
    rules = _policy_rules(acl, "channel")
    puts = [k for r in rules if "put" in r["messages"] and "ingress" in r["flows"]
            for k in r["key_exprs"]]
    assert puts == [keys.channel_grant_pattern("lab")]
    serves = [k for r in rules if "declare_queryable" in r["messages"] and "ingress" in r["flows"]
              and r["id"] != "read" for k in r["key_exprs"]]
    assert serves == [keys.channel_info_key("lab")]
    assert not [r for r in rules if "liveliness_token" in r["messages"]
                and "ingress" in r["flows"]]
    robot_1 = keys.robot_name(1)
    topics = [keys.channel_grant_key("lab", robot_1), keys.channel_job_key("lab", robot_1),
              keys.robot_key("lab", "quantum", 1), keys.update_key("lab", None)]
    assert forbidden_puts("lab", "channel", topics) == topics[1:]
    assert forbidden_puts("lab", "robot-1", topics) == [topics[0], topics[3]]
    assert forbidden_puts("lab", "coordinator", [keys.channel_job_key("lab", "coordinator"),
                                                 keys.channel_job_key("lab", robot_1)]) == [
        keys.channel_job_key("lab", robot_1)]


def test_forbidden_puts_name_what_the_routers_would_drop():
    topics = [keys.update_key("lab", None), keys.robot_key("lab", "quantum", 3),
              keys.global_key("lab"), keys.robot_key("lab", "quantum", 2),
              keys.robot_key("lab", "status", 2)]
    assert forbidden_puts("lab", "robot-2", topics) == topics[:3]
    assert forbidden_puts("lab", "coordinator", topics) == topics[1:2] + topics[3:]
    assert forbidden_puts("lab", "observer", topics) == topics
    assert allowed_puts("lab", "observer") == []


def test_bad_arguments_name_the_field_and_a_folder_is_never_half_written(tmp_path):
    with pytest.raises(ConfigError, match="robots"):
        plan(robots=0)
    with pytest.raises(ConfigError, match="routers"):
        plan(robots=1, routers=0)
    with pytest.raises(ConfigError, match="swarm"):
        plan(robots=1, swarm="a/b")
    with pytest.raises(ConfigError, match="address"):
        plan(robots=1, routers=3, addresses=["10.0.0.1", "10.0.0.2"])
    with pytest.raises(ConfigError, match="as"):
        parse_node("robot-0")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not empty"):
        init_secure(tmp_path / "taken", plan(robots=1))
    assert [p.name for p in (tmp_path / "taken").iterdir()] == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]  # no leftovers
    with pytest.raises(ConfigError, match="secure folder"):
        SecureFolder.open(tmp_path / "taken")


def test_router_certificates_name_their_addresses(tmp_path):
    from cryptography import x509

    folder = init_secure(tmp_path / "s", plan(robots=1, addresses=["10.1.2.3"]))
    cert = x509.load_pem_x509_certificate((folder / "router.crt").read_bytes())
    names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert [str(ip) for ip in names.get_values_for_type(x509.IPAddress)] == ["10.1.2.3"]
    assert "router" in names.get_values_for_type(x509.DNSName)


def test_loopback_endpoints_are_told_from_exposed_ones():
    from qswarm_net.cli.router_cmd import is_loopback_endpoint

    assert is_loopback_endpoint("tcp/127.0.0.1:7447")
    assert is_loopback_endpoint("tcp/127.3.0.1:7447")
    assert is_loopback_endpoint("tcp/[::1]:7447")
    assert is_loopback_endpoint("tcp/localhost:7447")
    assert not is_loopback_endpoint("tcp/0.0.0.0:7447")
    assert not is_loopback_endpoint("tcp/[::]:7447")
    assert not is_loopback_endpoint("tls/10.0.0.1:7447")
