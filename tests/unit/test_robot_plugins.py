"""Robots by name: the `[IDS=]SPEC` entries, loading a class, hosting it on the runtime."""

from __future__ import annotations

import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.robots import Robot
from qswarm_net.swarm import Mission, hosted_robot, load_robot
from qswarm_net.swarm._plugins import absolute_robot_entries, parse_robot_entry
from qswarm_net.testing._processes import robot_entries
from robot_agent import RobotAgent


class Quiet(Robot):
    def on_message(self, message, sender):
        pass


def test_entries_name_ids_or_every_robot():
    assert parse_robot_entry("1-3,7=pkg.mod:Name") == ((1, 2, 3, 7), "pkg.mod:Name")
    assert parse_robot_entry("pkg.mod:Name") == (None, "pkg.mod:Name")
    for bad in ("5=", "0=pkg:Name", "x=pkg:Name"):
        with pytest.raises(ConfigError) as err:
            parse_robot_entry(bad)
        assert err.value.field == "robot"
    with pytest.raises(ConfigError) as err:
        Mission.checked(robot=["3-1=pkg:Name"])
    assert err.value.field == "robot"


def test_a_class_loads_from_a_module_or_a_file(tmp_path):
    assert load_robot(f"{__name__}:Quiet") is Quiet
    path = tmp_path / "mine.py"
    path.write_text("from qswarm_net.robots import Robot\nclass Mine(Robot):\n    pass\n")
    cls = load_robot(f"{path}:Mine")
    assert issubclass(cls, Robot) and cls.__name__ == "Mine"
    (entry,) = absolute_robot_entries([f"2={path}:Mine"])
    assert entry == f"2={path.resolve()}:Mine"


def test_a_hosted_robot_runs_its_hooks_on_the_runtime():
    hosted = hosted_robot(Quiet)
    assert issubclass(hosted, Quiet) and issubclass(hosted, RobotAgent)
    assert hosted.on_message is Quiet.on_message and hosted.mix is Robot.mix
    assert hosted_robot(RobotAgent) is RobotAgent  # the reference robot as it is
    assert hosted_robot(Quiet) is hosted  # one class per robot class


def test_a_process_swarm_names_a_class_by_its_file():
    (entry,) = robot_entries({(4, 5): Quiet})
    assert entry == f"4-5={__file__}:Quiet"

    class Local(Robot):
        pass

    with pytest.raises(ConfigError, match="inside a function"):
        robot_entries({1: Local})
