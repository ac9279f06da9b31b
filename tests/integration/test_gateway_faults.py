"""Gateway mode with real processes: a gateway killed mid-mission. Its site's robots are
counted missing while it is away, the other site goes on, and the robots are counted again
once a restarted gateway serves the site; the mission ends with its result."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.asyncio

ROBOT = ("--link", "ideal", "--strategy", "cptp", "--seed", "3")
# a round without a site's reports closes after stall_s; the others are done in milliseconds
MISSION = (*ROBOT, "--gateways", "2", "--iterations", "60", "--tolerance", "0",
           "--coordinator", "stall_s=0.5")
SITE_1 = 2  # robots 1 and 3 of 1..4 (robot i is in site i mod 2)


async def test_a_killed_gateways_robots_are_missing_until_a_restarted_one_serves_them(
        process_swarm):
    procs = await process_swarm()
    await procs.start_router()
    coordinator = await procs.start_coordinator(*MISSION, robots=4)
    gateways = [await procs.start_gateway(site, *MISSION) for site in (0, 1)]
    agents = await procs.start_agents("1-4", *ROBOT)
    killed_at = (await procs.wait_round(3))["round"]
    procs.kill(gateways[1])
    assert await procs.wait_exit(gateways[1]) == -9
    await procs.wait_round(killed_at + 2)  # rounds go on without site 1
    successor = await procs.start_gateway(1, *MISSION)
    assert await procs.wait_exit(coordinator) == 0
    assert await procs.wait_exit(agents) == 0
    assert await procs.wait_exit(gateways[0]) == 0 and await procs.wait_exit(successor) == 0
    result = procs.result(coordinator)
    rounds = result["rounds"]
    assert len(rounds) == 61 and result["final"]["members"] == [1, 2, 3, 4]
    assert all(r["reports"] >= 4 - SITE_1 for r in rounds)  # site 0 was never missing
    away = [r for r in rounds if r["partials"] == 1]
    assert away and all(r["reports"] == 2 and r["missing"] == SITE_1 for r in away)
    assert all(r["partials"] == 2 and r["reports"] == 4 for r in rounds[:killed_at + 1])
    back = rounds[max(r["round"] for r in away) + 1:]
    assert back and all(r["partials"] == 2 and r["reports"] == 4 and r["missing"] == 0
                        for r in back)  # the restarted gateway counts its site again
    served = procs.result(successor)
    assert served["complete"] and served["counters"]["partials"] == len(back)
