"""Key expressions: builders, patterns, routing of every kind, parsing."""

from __future__ import annotations

import numpy as np
import pytest

import protocol as p
from protocol import keys

PSI = np.full(4, 0.5)


def test_builders() -> None:
    assert keys.ROOT == "qswarm"
    assert keys.robot_key("s1", p.Family.STATUS, 7) == "qswarm/s1/status/7"
    assert keys.robot_key("s1", "motion", 0) == "qswarm/s1/motion/0"
    assert keys.update_key("s1", 42) == "qswarm/s1/update/42"
    assert keys.update_key("s1", None) == "qswarm/s1/update/all"
    assert keys.global_key("s1") == "qswarm/s1/global"
    assert keys.alive_robot_key("s1", 3) == "qswarm/s1/alive/robot/3"
    assert keys.alive_coordinator_key("s1") == "qswarm/s1/alive/coordinator"
    assert keys.alive_pattern("s1") == "qswarm/s1/alive/**"
    assert keys.state_key("s1") == "qswarm/s1/coordinator/state"
    assert keys.swarm_pattern("s1") == "qswarm/s1/**"
    assert keys.family_pattern("s1", p.Family.QUANTUM) == "qswarm/s1/quantum/*"
    assert keys.family_pattern("s1", "update") == "qswarm/s1/update/*"
    assert keys.family_pattern("s1", p.Family.GLOBAL) == "qswarm/s1/global"
    assert keys.update_pattern("s1") == "qswarm/s1/update/**"
    assert keys.swarm_prefix("s1") == "qswarm/s1/"


def test_queryable_keys() -> None:
    assert keys.mission_key("lab") == "qswarm/lab/coordinator/mission"
    assert keys.mission_start_key("lab") == "qswarm/lab/coordinator/start"
    assert keys.any_alive_pattern() == "qswarm/*/alive/**"
    assert keys.swarm_of(keys.alive_coordinator_key("lab")) == "lab"
    assert keys.swarm_of("qswarm-channel/lab/info") is None
    assert keys.swarm_of("qswarm") is None
    assert keys.host_key("lab", "agents-12") == "qswarm/lab/host/agents-12"
    assert keys.host_pattern("lab") == "qswarm/lab/host/*"
    with pytest.raises(p.ProtocolError):
        keys.host_key("lab", "a/b")


def test_channel_keys() -> None:
    assert keys.channel_info_key("lab") == "qswarm-channel/lab/info"
    assert keys.channel_job_key("lab", "robot-1") == "qswarm-channel/lab/job/robot-1"
    assert keys.channel_job_pattern("lab") == "qswarm-channel/lab/job/*"
    assert keys.channel_grant_key("lab", "coordinator") == "qswarm-channel/lab/grant/coordinator"
    assert keys.channel_grant_pattern("lab") == "qswarm-channel/lab/grant/**"
    assert keys.channel_pattern("lab") == "qswarm-channel/lab/**"


def test_robot_name_is_the_one_node_name_of_a_robot() -> None:
    from qswarm_net import security

    assert keys.robot_name(7) == "robot-7"
    assert security.robot_name is keys.robot_name
    assert security.parse_node(keys.robot_name(12)).robot_id == 12
    for bad in (-1, 1.0, "3", 2**32):
        with pytest.raises(p.ProtocolError):
            keys.robot_name(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["a", "Swarm_01", "x-y", "A" * 64, "0"])
def test_valid_swarm_names(name: str) -> None:
    assert keys.validate_swarm(name) == name


@pytest.mark.parametrize(
    "name",
    ["", "a/b", "a*", "**", "$x", "a?b", "a#b", "a b", "tab\t", "A" * 65, "é", 3, None, "a\n"],
)
def test_invalid_swarm_names(name: object) -> None:
    with pytest.raises(p.ProtocolError) as info:
        keys.validate_swarm(name)  # type: ignore[arg-type]
    assert info.value.field == "swarm"
    with pytest.raises(p.ProtocolError):
        keys.global_key(name)  # type: ignore[arg-type]


def test_unhashable_swarm_is_a_protocol_error() -> None:
    with pytest.raises(p.ProtocolError):
        keys.swarm_pattern(["s"])  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [-1, 2**32, True, 1.0, "1", None])
def test_invalid_ids(bad: object) -> None:
    with pytest.raises(p.ProtocolError):
        keys.robot_key("s", p.Family.STATUS, bad)  # type: ignore[arg-type]
    with pytest.raises(p.ProtocolError):
        keys.alive_robot_key("s", bad)  # type: ignore[arg-type]
    with pytest.raises(p.ProtocolError):
        keys.key_for(p.TaskClaim(1, 1.0), "s", bad)  # type: ignore[arg-type]


def test_invalid_family() -> None:
    with pytest.raises(p.ProtocolError) as info:
        keys.robot_key("s", "weather", 1)
    assert info.value.field == "family"


ROUTED = [
    (p.StatusUpdate(0.5, 1, 0), "qswarm/s/status/9"),
    (p.PositionUpdate(0, 0, 0), "qswarm/s/localization/9"),
    (p.TaskClaim(1, 2.0), "qswarm/s/task/9"),
    (p.MoveIntent(0, 0, 0, 0, 1), "qswarm/s/motion/9"),
    (p.Decision(1, 0.5, 3), "qswarm/s/info/9"),
    (p.RoleAssignment(2, 1), "qswarm/s/roles/9"),
    (p.StateReport(0, p.Encoding.PLANE, PSI, 0, 0, 0), "qswarm/s/quantum/9"),
    (p.RoundSummary(0, 0.5, 1, 0), "qswarm/s/quantum/9"),
    (p.MissionStart(1, 0, 0), "qswarm/s/global"),
    (p.MissionPause(1), "qswarm/s/global"),
    (p.MissionResume(1), "qswarm/s/global"),
    (p.MissionComplete(1, True), "qswarm/s/global"),
    (p.GlobalAlert(0, 0, "hi"), "qswarm/s/global"),
    (p.MixingUpdate(0, PSI, [9], [0.5]), "qswarm/s/update/all"),
    (p.TargetCloud(0, 0, 0, 1), "qswarm/s/update/all"),
]


@pytest.mark.parametrize(("msg", "key"), ROUTED, ids=[type(m).__name__ for m, _ in ROUTED])
def test_key_for(msg: p.Message, key: str) -> None:
    assert keys.key_for(msg, "s", 9) == key


@pytest.mark.parametrize(("msg", "key"), ROUTED, ids=[type(m).__name__ for m, _ in ROUTED])
def test_key_for_a_message_class_is_the_key_of_its_messages(msg: p.Message, key: str) -> None:
    assert keys.key_for(type(msg), "s", 9) == key


def test_key_for_every_family_of_robot_traffic() -> None:
    for cls in p.MESSAGE_CLASSES.values():
        if cls.FAMILY not in (p.Family.GLOBAL, p.Family.UPDATE):
            assert keys.family_pattern("s", cls.FAMILY)[:-1] in keys.robot_key("s", cls.FAMILY, 1)


def test_key_for_addressed_updates() -> None:
    assert keys.key_for(p.MixingUpdate(0, PSI, [9], [0.5]), "s", 0, to=9) == "qswarm/s/update/9"
    assert keys.key_for(p.TargetCloud(0, 0, 0, 1), "s", 0, 5) == "qswarm/s/update/5"
    with pytest.raises(p.ProtocolError) as info:
        keys.key_for(p.StatusUpdate(0.5, 1, 0), "s", 1, to=2)
    assert info.value.field == "to"
    with pytest.raises(p.ProtocolError):
        keys.key_for(object(), "s", 1)  # type: ignore[arg-type]


PARSED = [
    ("qswarm/s/status/9", keys.ParsedKey("s", "status", 9, False)),
    ("qswarm/s/quantum/0", keys.ParsedKey("s", "quantum", 0, False)),
    ("qswarm/s/update/4294967295", keys.ParsedKey("s", "update", 2**32 - 1, False)),
    ("qswarm/s/update/all", keys.ParsedKey("s", "update", None, True)),
    ("qswarm/s/global", keys.ParsedKey("s", "global", None, True)),
    ("qswarm/s/alive/robot/12", keys.ParsedKey("s", "alive", 12, False)),
    ("qswarm/s/alive/coordinator", keys.ParsedKey("s", "alive", 0, False)),
    ("qswarm/s/coordinator/state", keys.ParsedKey("s", "coordinator", 0, False)),
]


@pytest.mark.parametrize(("key", "parsed"), PARSED)
def test_parse_key(key: str, parsed: keys.ParsedKey) -> None:
    assert keys.parse_key(key) == parsed


def test_parse_inverts_every_builder() -> None:
    for msg, _ in ROUTED:
        for sender in (0, 1, 65535, 2**32 - 1):
            key = keys.key_for(msg, "swarm-A", sender)
            parsed = keys.parse_key(key)
            assert parsed.swarm == "swarm-A"
            if parsed.broadcast:
                assert parsed.node is None and parsed.family in ("global", "update")
            else:
                assert parsed.node == sender and parsed.family == msg.FAMILY.value
    for robot in (0, 7, 2**32 - 1):
        assert keys.parse_key(keys.alive_robot_key("x", robot)).node == robot
        assert keys.parse_key(keys.update_key("x", robot)).node == robot


@pytest.mark.parametrize(
    "key",
    [
        "", "qswarm", "qswarm/s", "other/s/status/1", "qswarm/s/status", "qswarm/s/status/x",
        "qswarm/s/status/-1", "qswarm/s/status/01", "qswarm/s/status/4294967296",
        "qswarm/s/status/1/2",
        "qswarm/s/weather/1", "qswarm/s/global/1", "qswarm/s/update/*", "qswarm/*/status/1",
        "qswarm/s/alive/robot", "qswarm/s/alive/robot/x", "qswarm/s/alive/other",
        "qswarm/s/coordinator/x",
        "qswarm/s/status/１", "qswarm//status/1", "qswarm/s/status/+1", "qswarm/s/alive/**",
    ],
)
def test_keys_that_are_not_ours(key: str) -> None:
    with pytest.raises(p.ProtocolError):
        keys.parse_key(key)


def test_parse_key_rejects_non_str() -> None:
    with pytest.raises(p.ProtocolError):
        keys.parse_key(b"qswarm/s/global")  # type: ignore[arg-type]
