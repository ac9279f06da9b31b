"""A pytest test of your own robot (examples/my_robot.py) in a mixed swarm over ZigBee.

Run it with `pytest examples/test_my_robot.py` where qswarm-net is installed with its test
toolkit (`pip install 'qswarm-net[testing]'`): the `qswarm` plugin gives `swarm_factory`.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("my_robot", Path(__file__).with_name(
    "my_robot.py"))
my_robot = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(my_robot)

ZIGBEE = {"link": "zigbee", "strategy": "cptp", "time_scale": 10.0, "seed": 3}
ROUNDS = 12


@pytest.mark.asyncio
async def test_cautious_robots_converge_slower_but_converge(swarm_factory):
    reference = await swarm_factory(robots=6, **ZIGBEE)
    plain = await reference.run_rounds(ROUNDS)
    mixed = await swarm_factory(robots=6, robot={(4, 5, 6): my_robot.Cautious}, **ZIGBEE)
    rounds = await mixed.run_rounds(ROUNDS)

    assert rounds[-1].trace_distance < rounds[0].trace_distance  # the swarm still converges
    assert rounds[-1].trace_distance > plain[-1].trace_distance  # but more slowly
    cautious = [mixed.swarm.agents[i] for i in (4, 5, 6)]
    assert all(isinstance(robot, my_robot.Cautious) for robot in cautious)
    assert not isinstance(mixed.swarm.agents[1], my_robot.Cautious)
    assert mixed.coordinator.members() == frozenset(range(1, 7))
