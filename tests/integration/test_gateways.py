"""Gateway mode in one process: a seeded mission with gateways gives the flat mission's D_k
round by round, summing one PartialDensity per gateway per round, and the coordinator
refuses a stale or duplicate partial."""

from __future__ import annotations

import asyncio
import itertools

import numpy as np
import pytest

from coordinator import Coordinator, CoordinatorConfig, gateway_id
from coordinator.partials import partial_message, site_sums
from protocol import Encoding
from qswarm_net.errors import ConfigError
from qswarm_net.swarm import Mission, open_swarm
from qswarm_net.transport import SessionConfig, open_session

from testkit import free_port

_names = itertools.count()


async def _run(strategy: str, gateways: int) -> tuple[list[dict], list[dict], list[dict]]:
    swarm_name = f"gw{next(_names)}"
    session = SessionConfig(swarm=swarm_name, listen=(f"tcp/127.0.0.1:{free_port()}",))
    mission = Mission.checked(robots=40, strategy=strategy, iterations=8, tolerance=0.0,
                              seed=3, swarm=swarm_name, gateways=gateways)
    async with open_swarm(mission, session=session) as swarm:
        result = await swarm.run()
        gateway_counters = [dict(g.counters) for g in swarm.gateways]
        robots = [dict(a.counters) for a in swarm.agents.values()]
    return result.rounds, gateway_counters, robots


@pytest.mark.asyncio
@pytest.mark.parametrize("strategy", ["cptp", "hybrid"])
async def test_four_gateways_give_the_flat_missions_distance_every_round(strategy):
    flat, _, _ = await _run(strategy, 0)
    sited, gateways, robots = await _run(strategy, 4)
    assert len(flat) == len(sited) == 9
    for a, b in zip(flat, sited, strict=True):
        assert abs(a["trace_distance"] - b["trace_distance"]) < 1e-9, a["round"]
        assert b["partials"] == 4 and a["partials"] == 0
        assert a["reports"] == b["reports"] == 40 and b["missing"] == 0
        if a["predicted_distance"] is None:
            assert b["predicted_distance"] is None
        else:  # the model's rate, one round late, is the same rate
            assert abs(a["predicted_distance"] - b["predicted_distance"]) < 1e-9
    assert [g["partials"] for g in gateways] == [9] * 4
    assert all(c["applied"] == 8 and not c.get("not_addressed") for c in robots)


def test_gateways_need_broadcast_updates_and_a_strategy_whose_gamma_is_local():
    from qswarm_net.baselines import Classical

    with pytest.raises(ConfigError) as caught:
        CoordinatorConfig(strategy="cptp", gateways=2, broadcast=False)
    assert caught.value.field == "gateways"
    with pytest.raises(ConfigError) as caught:
        CoordinatorConfig(strategy="cptp", params=Classical(), gateways=2)
    assert caught.value.field == "gateways"


def test_a_gateways_site_is_one_of_the_missions():
    from qswarm_net.swarm import check_site

    with pytest.raises(ConfigError) as caught:
        check_site(Mission.checked(robots=4), 0)
    assert caught.value.field == "gateways"
    for site in (-1, 2, True):
        with pytest.raises(ConfigError) as caught:
            check_site(Mission.checked(robots=4, gateways=2), site)
        assert caught.value.field == "site"
    check_site(Mission.checked(robots=4, gateways=2), 1)


@pytest.mark.asyncio
async def test_a_stale_or_duplicate_partial_is_refused_and_counted():
    swarm_name = f"gw{next(_names)}"
    config = SessionConfig(swarm=swarm_name, listen=(f"tcp/127.0.0.1:{free_port()}",))
    async with open_session(config) as session:
        robot = session.open_bus(4)
        gateway = session.open_bus(gateway_id(0), role=None, announce=False)
        bus = session.open_bus(0, role="coordinator")
        coordinator = Coordinator(bus, CoordinatorConfig(
            strategy="cptp", encoding="plane", expected_robots=1, gateways=2, iterations=3,
            tolerance=0.0, stall_s=0.5))
        task = asyncio.create_task(coordinator.run())
        await coordinator.listening.wait()
        psi = np.full((1, 4), 0.5, dtype=complex)
        sums = site_sums(Encoding.PLANE, psi, [[1.0, 1.0]], [0.2], arena=(10.0, 10.0),
                         target=(8.0, 8.0), sighting=0.95)
        ids = np.array([4], dtype=np.uint32)
        assert await gateway.publish(partial_message(5, 0, Encoding.PLANE, ids, sums,
                                                     (0, 0.0, 0)))  # a later round: stale
        assert await gateway.publish(partial_message(0, 0, Encoding.PLANE, ids, sums,
                                                     (0, 0.0, 0)))
        assert await gateway.publish(partial_message(0, 0, Encoding.PLANE, ids, sums,
                                                     (0, 0.0, 0)))  # the same site again
        record = await coordinator.wait_round(0, timeout=20.0)
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        await robot.aclose()
    assert record.partials == 1 and record.reports == 1
    assert coordinator.counters["partial_stale"] == 1
    assert coordinator.counters["partial_duplicate"] == 1
