"""Private endpoints, unique swarm names and key resolution of the test toolkit."""

from __future__ import annotations

import socket

import pytest

from protocol import keys
from protocol.keys import validate_swarm
from qswarm_net.errors import ConfigError
from qswarm_net.testing import free_endpoint, swarm_key, unique_swarm_name
from qswarm_net.transport import SessionConfig


def test_free_endpoint_is_a_bindable_loopback_tcp_endpoint():
    endpoint = free_endpoint()
    SessionConfig(listen=(endpoint,))  # a valid Zenoh endpoint
    proto, _, address = endpoint.partition("/")
    host, _, port = address.rpartition(":")
    assert (proto, host) == ("tcp", "127.0.0.1")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, int(port)))  # free: nothing holds it after the call


def test_unique_swarm_names_are_valid_and_distinct():
    names = {unique_swarm_name() for _ in range(200)}
    assert len(names) == 200
    for name in names:
        assert validate_swarm(name) == name
    assert unique_swarm_name("mine").startswith("mine-")


def test_unique_swarm_name_rejects_a_prefix_that_makes_it_invalid():
    with pytest.raises(ConfigError) as info:
        unique_swarm_name("no/slashes")
    assert info.value.field == "prefix"


@pytest.mark.parametrize(
    ("key", "full"),
    [
        ("quantum/3", keys.robot_key("s1", "quantum", 3)),
        ("/update/all", keys.update_key("s1", None)),
        (keys.global_key("s1"), keys.global_key("s1")),
    ],
)
def test_swarm_key_resolves_relative_and_full_keys(key, full):
    assert swarm_key("s1", key) == full


@pytest.mark.parametrize(
    "key", ["", "/", keys.robot_key("other", "quantum", 3), "quantum//3", "quantum/*", "update/**",
            "a?b"]
)
def test_swarm_key_refuses_keys_outside_the_swarm_or_with_wildcards(key):
    with pytest.raises(ConfigError) as info:
        swarm_key("s1", key)
    assert info.value.field == "key"


def test_the_package_exports_what_it_lists():
    import qswarm_net.testing as testing

    for name in testing.__all__:
        assert getattr(testing, name) is not None
    assert dir(testing) == testing.__all__
    with pytest.raises(AttributeError):
        testing.not_a_name  # noqa: B018
