"""`Mission`, the one declaration of a mission: its checks, its file, its flags, and the one
assembly that turns it into nodes."""

from __future__ import annotations

import argparse
import ast
import json
from pathlib import Path

import msgspec
import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.swarm import (
    Mission,
    RobotAssembly,
    coordinator_config,
    mission_from,
    mission_link,
    read_mission_file,
    swarm_ids,
)

ROOT = Path(__file__).resolve().parents[2]


def _parse(command: str, argv: list[str]) -> argparse.Namespace:
    import importlib

    module = importlib.import_module(f"qswarm_net.cli.{command}_cmd")
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    return parser.parse_args(argv)


def _mission(command: str, argv: list[str]) -> Mission:
    from qswarm_net.cli._flags import mission_from_args

    return mission_from_args(_parse(command, argv))


def test_the_defaults_are_the_documented_run_defaults():
    m = Mission.checked()
    assert (m.robots, m.link, m.strategy, m.iterations, m.tolerance, m.seed) == (
        10, "ideal", "hybrid", 200, 1e-3, 0)
    assert m.target_xy == (8.0, 8.0) and m.arena == (10.0, 10.0) and m.broadcast


@pytest.mark.parametrize("fields, field", [
    ({"robots": 0}, "robots"),
    ({"robots": 20_000}, "robots"),  # more than one broadcast carries
    ({"strategy": "greedy"}, "strategy"),
    ({"encoding": "cube"}, "encoding"),
    ({"time_scale": 0.0}, "time_scale"),
    ({"target": (11.0, 1.0)}, "target"),
    ({"swarm": "a/b"}, "swarm"),
    ({"agent": {"max_sped": 1.0}}, "agent.max_sped"),
    ({"agent": {"max_speed": -1.0}}, "agent.max_speed"),
    ({"agent": {"seed": 3}}, "agent.seed"),  # the assembly sets it from the mission
    ({"strategy_params": {"eta": 2.0}}, "strategy_params.eta"),
    ({"coordinator": {"stall_s": -1.0}}, "coordinator.stall_s"),
    ({"initial_states": [[[1.0, 0.0]]]}, "initial_states"),
    ({"colour": "red"}, "colour"),
])
def test_a_value_out_of_range_names_its_field(fields, field):
    with pytest.raises(ConfigError) as err:
        Mission.checked(**fields)
    assert err.value.field == field


def test_the_json_form_round_trips():
    m = Mission.checked(robots=7, link="zigbee", time_scale=5, agent={"max_speed": 0.7},
                        strategy="cptp",
                        strategy_params={"eta": 0.3}, target=(2, 3))
    assert mission_from(json.loads(m.to_json())) == m
    assert m.replace(robots=8).robots == 8
    with pytest.raises(ConfigError):
        m.replace(robots=-1)


def test_a_file_is_flat_keys_and_tables(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('robots = 7\nstrategy = "cptp"\ntime_scale = 5\ntarget = [5, 6]\n'
                    '[agent]\nmax_speed = 0.6\n[strategy_params]\neta = 0.4\n')
    m = mission_from(read_mission_file(path), source=str(path))
    assert (m.robots, m.strategy, m.time_scale, m.target) == (7, "cptp", 5.0, (5.0, 6.0))
    assert m.agent == {"max_speed": 0.6} and m.strategy_params == {"eta": 0.4}


@pytest.mark.parametrize("text, key, allowed", [
    ("robotz = 7\n", "robotz", "robots"),
    ('robots = "many"\n', "robots", "int"),
    ("robots = 0\n", "robots", ">= 1"),
    ('encoding = "cube"\n', "encoding", "plane+s"),
    ("[agent]\nmax_sped = 1\n", "agent.max_sped", "max_speed"),
])
def test_a_bad_file_names_the_file_the_key_and_what_is_allowed(tmp_path, text, key, allowed):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        mission_from(read_mission_file(path), source=str(path))
    assert err.value.field == f"{path}: {key}"
    assert allowed in err.value.reason


def test_a_file_that_is_not_toml_or_not_there_is_refused(tmp_path):
    bad = tmp_path / "m.toml"
    bad.write_text("robots = [\n")
    for path in (bad, tmp_path / "missing.toml"):
        with pytest.raises(ConfigError) as err:
            read_mission_file(path)
        assert err.value.field == "file"


@pytest.mark.parametrize("command", ["run", "launch", "coordinator"])
def test_a_flag_beats_the_file_whatever_its_value(tmp_path, command):
    path = tmp_path / "m.toml"
    path.write_text('robots = 7\nstrategy = "cptp"\npace = true\n[agent]\nmax_speed = 0.6\n'
                    'sensor_sigma = 0.1\n')
    assert _mission(command, ["--file", str(path)]).robots == 7
    # 10 is the default: it still wins over the file, because it was given
    m = _mission(command, ["--file", str(path), "--robots", "10", "--no-pace",
                           "--agent", "max_speed=0.9"])
    assert (m.robots, m.strategy, m.pace) == (10, "cptp", False)
    assert m.agent == {"max_speed": 0.9, "sensor_sigma": 0.1}  # merged key by key
    assert _mission(command, []).robots == 10  # no file: the default


def test_a_bad_flag_names_the_flag():
    from qswarm_net.cli._flags import mission_from_args

    for argv, field in ((["--robots", "0"], "--robots"),
                        (["--agent", "max_speed=abc"], "--agent max_speed")):
        with pytest.raises(ConfigError) as err:
            mission_from_args(_parse("run", argv))
        assert err.value.field == field


def test_every_mission_field_has_one_flag_made_from_its_declaration():
    from qswarm_net.cli._flags import NO_FLAG

    parser = argparse.ArgumentParser()
    from qswarm_net.cli import coordinator_cmd

    coordinator_cmd.add_arguments(parser)
    flags: dict[str, list] = {}
    for action in parser._actions:
        flags.setdefault(action.dest, []).append(action)
    for field in msgspec.inspect.type_info(Mission).fields:
        if field.name in NO_FLAG:
            assert field.name not in flags
            continue
        options = [o for a in flags[field.name] for o in a.option_strings]
        assert f"--{field.name.replace('_', '-')}" in options
        # the file can only win where no flag was given
        assert all(a.default is argparse.SUPPRESS for a in flags[field.name])
    # the agents process takes only what must agree with the coordinator, and the swarm
    agents = vars(_parse("agents", ["--ids", "1-3"]))
    assert "robots" not in agents and "iterations" not in agents


def test_the_assembly_builds_the_same_robot_for_either_runner():
    mission = Mission.checked(robots=30, link="zigbee", strategy="cptp", seed=4,
                              agent={"max_speed": 0.7}, strategy_params={"beta": 0.3},
                              step=0.5, pace=True)
    link = mission_link(mission)
    whole = RobotAssembly(mission, link, swarm_ids(mission))  # one process
    part = RobotAssembly(mission, link, swarm_ids(mission, (11, 12, 13)))  # agents 11-13
    for robot_id in (11, 12, 13):
        assert whole.config(robot_id) == part.config(robot_id)
    config = whole.config(12)
    assert (config.max_speed, config.beta, config.step_s, config.paced, config.seed) == (
        0.7, 0.3, 0.5, True, 4)
    coordinator = coordinator_config(mission)
    assert (coordinator.step_s, coordinator.paced, coordinator.expected_robots) == (
        0.5, True, 30)
    assert coordinator.params.beta == 0.3


def test_a_late_joiner_widens_the_ring():
    mission = Mission.checked(robots=10)
    assert len(swarm_ids(mission, (11,))) == 11
    assert list(swarm_ids(mission, (40,))) == [*range(1, 11), 40]


def test_initial_states_reach_their_robots():
    states = [[[1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
              [[0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]]
    mission = Mission.checked(robots=2, encoding="plane", initial_states=states)
    robots = RobotAssembly(mission, mission_link(mission), swarm_ids(mission))
    assert robots.config(2).initial_state == (0j, 1j, 0j, 0j)


# -- one assembly: the copies must not come back ---------------------------------------------

ASSEMBLED = {"CoordinatorConfig": "coordinator", "AgentConfig": "robot_agent"}


def _constructions(name: str) -> set[str]:
    """Modules of the library (outside the class's own package) that call `name(...)`."""
    found = set()
    for path in ROOT.glob("qswarm_net/**/*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                func = node.func
                called = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
                if called == name:
                    found.add(str(path.relative_to(ROOT)))
    return found


@pytest.mark.parametrize("name", sorted(ASSEMBLED))
def test_node_configs_are_built_in_the_assembly_alone(name):
    assert _constructions(name) == {"qswarm_net/swarm/_assembly.py"}


def test_no_mission_is_respelled_as_flags_for_a_child():
    """`launch` hands its children the mission file, never mission flags."""
    source = (ROOT / "qswarm_net/swarm/_launch.py").read_text(encoding="utf-8")
    for flag in ("--robots", "--strategy", "--seed", "--iterations", "--time-scale",
                 "--tolerance", "--encoding", "--target"):
        assert f'"{flag}"' not in source


def test_the_example_mission_file_is_a_valid_mission():
    path = ROOT / "examples" / "mission.toml"
    mission = mission_from(read_mission_file(path), source=str(path))
    assert mission.strategy_params and mission.agent  # it shows the tables too
