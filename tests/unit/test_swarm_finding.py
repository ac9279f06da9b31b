"""Where a command looks for its swarm: a flag beats QSWARM_CONNECT / QSWARM_SWARM, which
beat the default; and the command `qswarm run` prints when it had to take another port."""

from __future__ import annotations

import argparse

import pytest

from qswarm_net.cli._flags import add_mission_flags, mission_from_args
from qswarm_net.cli.run_cmd import watch_hint
from qswarm_net.errors import ConfigError
from qswarm_net.transport import SessionConfig, add_zenoh_arguments, config_from_args


def parse(*argv: str, swarm: bool = True) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser, swarm=swarm)
    if not swarm:
        add_mission_flags(parser)
    return parser.parse_args(list(argv))


@pytest.fixture
def env(monkeypatch):
    monkeypatch.delenv("QSWARM_CONNECT", raising=False)
    monkeypatch.delenv("QSWARM_SWARM", raising=False)
    return monkeypatch


def test_an_observer_connects_to_the_default_the_variable_or_the_flag(env):
    config = config_from_args(parse(), embedded=False)
    assert (config.connect, config.listen, config.swarm) == (
        ("tcp/127.0.0.1:7447",), (), "default")
    env.setenv("QSWARM_CONNECT", "tcp/127.0.0.1:7500, tcp/127.0.0.1:7501")
    env.setenv("QSWARM_SWARM", "lab")
    config = config_from_args(parse(), embedded=False)
    assert config.connect == ("tcp/127.0.0.1:7500", "tcp/127.0.0.1:7501")
    assert (config.mode, config.swarm) == ("client", "lab")
    config = config_from_args(parse("-e", "tcp/127.0.0.1:7600", "--swarm", "x"),
                              embedded=False)
    assert (config.connect, config.swarm) == (("tcp/127.0.0.1:7600",), "x")
    assert config_from_args(parse("-l", "tcp/127.0.0.1:7601"), embedded=False).connect == ()


def test_the_hub_listens_where_the_variable_says(env):
    env.setenv("QSWARM_CONNECT", "tcp/127.0.0.1:7502")
    config = config_from_args(parse(swarm=False), embedded=True, hub=True)
    assert (config.listen, config.connect) == (("tcp/127.0.0.1:7502",), ())
    other = config_from_args(parse(swarm=False), embedded=True)  # a coordinator, agents...
    assert (other.listen, other.connect) == ((), ("tcp/127.0.0.1:7502",))


def test_bad_variables_are_named(env):
    env.setenv("QSWARM_CONNECT", "localhost:7447")
    with pytest.raises(ConfigError) as err:
        config_from_args(parse(), embedded=False)
    assert err.value.field == "QSWARM_CONNECT"
    env.delenv("QSWARM_CONNECT")
    env.setenv("QSWARM_SWARM", "a/b")
    with pytest.raises(ConfigError) as err:
        config_from_args(parse(), embedded=False)
    assert err.value.field == "QSWARM_SWARM"
    with pytest.raises(ConfigError) as err:
        mission_from_args(parse(swarm=False))
    assert err.value.field == "QSWARM_SWARM"


def test_a_mission_takes_its_swarm_from_the_flag_the_file_the_variable_the_default(
        env, tmp_path):
    assert mission_from_args(parse(swarm=False)).swarm == "default"
    env.setenv("QSWARM_SWARM", "fromenv")
    assert mission_from_args(parse(swarm=False)).swarm == "fromenv"
    file = tmp_path / "m.toml"
    file.write_text('swarm = "fromfile"\n')
    assert mission_from_args(parse("--file", str(file), swarm=False)).swarm == "fromfile"
    assert mission_from_args(parse("--file", str(file), "--swarm", "flag",
                                   swarm=False)).swarm == "flag"


def test_run_prints_how_to_watch_it_when_it_moved_port(env):
    args = parse(swarm=False)
    moved = SessionConfig(swarm="default", listen=("tcp/127.0.0.1:7448",))
    assert watch_hint(args, moved) == (
        "watch it: QSWARM_CONNECT=tcp/127.0.0.1:7448 QSWARM_SWARM=default qswarm nodes")
    assert watch_hint(args, SessionConfig(listen=("tcp/127.0.0.1:7447",))) is None
    assert watch_hint(parse("-l", "tcp/127.0.0.1:7448", swarm=False), moved) is None
