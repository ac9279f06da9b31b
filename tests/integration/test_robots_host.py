"""The robots host is the same model as N `RobotAgent`s: a seeded mission gives the same
rounds, reports and moves either way; a robot with a hook of its own is stepped alone beside
the host; a link the host cannot model keeps one agent per robot."""

from __future__ import annotations

import numpy as np
import pytest

from protocol import MoveIntent, StateReport
from qswarm_net.robots import Robot
from qswarm_net.testing import SwarmHandle
from robot_agent import HostedRobot, RobotAgent

pytestmark = pytest.mark.asyncio

ROUNDS = 8
TOL = 1e-12
NO_SEPARATION = {"min_separation": 0.0}
"""The separation push reads the neighbours' intents as they arrive, which races with the
round (in both implementations alike): without it, where a robot goes is a function of the
seed and the updates alone."""


class Stubborn(Robot):
    """Never moves its state toward the target (its own `mix`)."""

    def mix(self, psi, gamma, target):
        return psi


RARE_PATHS = {**NO_SEPARATION, "fault_probability": 0.3, "sample_cloud": True,
              "battery_initial": 0.24, "battery_low": 0.2, "battery_critical": 0.15,
              "drain_per_m": 0.04, "drain_per_s": 0.0}
"""Seeded sensor faults and cloud samples (each robot's own Generators), and batteries
that cross their thresholds on the way (LowBattery, then home): drained per metre only,
since a drain per second would follow each robot's start time."""


async def _run(*, host: bool, strategy: str, agent: dict | None = None
               ) -> tuple[list, dict, dict]:
    async with SwarmHandle(10, strategy=strategy, seed=5, host=host,
                           agent=agent or NO_SEPARATION) as swarm:
        async with swarm.capture(StateReport) as reports, swarm.capture(MoveIntent) as moves:
            records = await swarm.run_rounds(ROUNDS)
        kinds = {type(a) for a in swarm.agents.values()}
        assert kinds == ({HostedRobot} if host else {RobotAgent})
        said = {(e.sender, e.message.round): e.message for e in reports}
        went = {}
        for e in moves:  # each robot's moves in order
            went.setdefault(e.sender, []).append((e.message.x, e.message.y, e.message.vx,
                                                  e.message.vy))
        final = {i: (a.position, a.psi, a.proximity, a.last_round, a.report_round)
                 for i, a in swarm.agents.items()}
        counted = {i: {k: a.counters[k] for k in RARE_COUNTERS}
                   for i, a in swarm.agents.items()}
        return [(r.round, r.reports, r.trace_distance) for r in records], said, \
            {"moves": went, "final": final, "counted": counted,
             "modes": {i: a.mode for i, a in swarm.agents.items()}}


RARE_COUNTERS = ("sensor_fault", "low_battery", "critical_battery", "battery_return",
                 "moves", "reports", "applied")


@pytest.mark.parametrize(("strategy", "agent"), [("cptp", None), ("pure-cptp", None),
                                                 ("cptp", RARE_PATHS)])
async def test_the_host_runs_the_same_mission_as_one_agent_per_robot(strategy, agent):
    alone_rounds, alone_said, alone = await _run(host=False, strategy=strategy, agent=agent)
    host_rounds, host_said, hosted = await _run(host=True, strategy=strategy, agent=agent)
    assert hosted["counted"] == alone["counted"]
    assert hosted["modes"] == alone["modes"]
    if agent is RARE_PATHS:  # the rare paths were taken
        assert sum(c["sensor_fault"] for c in alone["counted"].values()) > 5
        assert sum(c["battery_return"] for c in alone["counted"].values()) > 0
    assert [r[:2] for r in host_rounds] == [r[:2] for r in alone_rounds]
    assert [r[2] for r in host_rounds] == pytest.approx([r[2] for r in alone_rounds], abs=TOL)
    # the same reports, robot by robot and round by round
    common = sorted(set(alone_said) & set(host_said))
    assert len(common) >= 10 * ROUNDS
    for key in common:
        a, h = alone_said[key], host_said[key]
        assert h.amplitudes == pytest.approx(a.amplitudes, abs=TOL), key
        assert (h.x, h.y, h.proximity) == pytest.approx((a.x, a.y, a.proximity), abs=TOL), key
    # the same moves, and the same state at the end
    for robot, moves in alone["moves"].items():
        n = min(len(moves), len(hosted["moves"][robot]))
        assert n >= ROUNDS - 1
        assert np.array(hosted["moves"][robot][:n]) == pytest.approx(np.array(moves[:n]),
                                                                     abs=TOL)
    for robot, (pos, psi, prox, last, report) in alone["final"].items():
        hpos, hpsi, hprox, hlast, hreport = hosted["final"][robot]
        assert (hlast, hreport) == (last, report)
        assert hpos == pytest.approx(pos, abs=TOL)
        assert hpsi == pytest.approx(psi, abs=TOL)
        assert hprox == pytest.approx(prox, abs=TOL)


async def test_a_robot_with_its_own_hook_is_stepped_alone_beside_the_host():
    async with SwarmHandle(5, strategy="cptp", seed=2, robot={5: Stubborn}) as swarm:
        first = await swarm.run_rounds(1)
        agents = swarm.swarm.agents
        assert isinstance(agents[5], Stubborn)
        assert all(isinstance(agents[i], HostedRobot) for i in range(1, 5))
        stubborn, hosted = agents[5].psi, agents[4].psi
        records = first + await swarm.run_rounds(5)
        assert all(r.reports == 5 for r in records)
        assert min(agents[i].counters["applied"] for i in range(1, 6)) >= 5
        assert agents[5].psi == pytest.approx(stubborn, abs=0.0)  # its own mix: no change
        assert agents[4].psi != pytest.approx(hosted, abs=1e-6)  # the host's mixes


async def test_a_lossy_link_keeps_one_agent_per_robot():
    async with SwarmHandle(3, link="zigbee", strategy="cptp", seed=1) as swarm:
        await swarm.run_rounds(2)
        assert all(type(a) is RobotAgent for a in swarm.swarm.agents.values())


@pytest.mark.parametrize("host", [False, True])
async def test_the_neighbours_intents_are_heard_on_their_own_keys(host):
    """Each MoveIntent reaches the six robots that have its sender for a ring neighbour,
    from the put (one session: no Zenoh subscriber on the family), and is counted once per
    robot that heard it, by the host as by one agent per robot."""
    async with SwarmHandle(10, strategy="cptp", seed=5, host=host) as swarm:
        await swarm.run_rounds(3)
        messages = swarm.stats()["messages"]
        sent = messages["sent_by_family"]["motion"]
        assert sent >= 10 * 2
        assert messages["delivered_by_family"]["motion"] == 6 * sent
        counts = swarm.swarm.hub.intake_counts()
        assert counts["local"] >= sent
        assert (counts["remote"], counts["unheard"]) == (0, 0)
