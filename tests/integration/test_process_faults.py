"""Process faults with real processes: a router, a coordinator and agents processes, each
started by the `process_swarm` fixture and stopped by its own pid."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.asyncio

ROBOT = ("--link", "ble", "--strategy", "cptp")  # ble: rounds of ~0.1 s, long enough to hit


async def _swarm(process_swarm, *, iterations: int = 40, tolerance: str = "0"):
    procs = await process_swarm()
    coordinator, agents = await procs.start_swarm(
        *ROBOT, robots=4, processes=2,
        mission=("--iterations", str(iterations), "--tolerance", tolerance))
    return procs, coordinator, agents


async def test_agents_whose_flags_differ_ids_alive_or_a_second_coordinator_refuse(process_swarm):
    procs, _coordinator, _agents = await _swarm(process_swarm, iterations=100000)
    await procs.wait_round(0)
    other = await procs.start_agents("5-6", "--link", "ble", "--strategy", "hybrid")
    assert await procs.wait_exit(other) == 2
    log = procs.log(other)
    assert "--strategy hybrid here, cptp in the mission" in log
    twice = await procs.start_agents("2-3", *ROBOT)
    assert await procs.wait_exit(twice) == 2
    assert "robot 2 is already alive" in procs.log(twice)
    state = await procs.state()
    assert state["members"] == [1, 2, 3, 4]
    second = await procs.start_coordinator(*ROBOT, "--join-timeout", "0.5", robots=4)
    assert await procs.wait_exit(second) == 2
    assert "a coordinator is already alive" in procs.log(second)


async def test_sigkill_of_an_agents_process_the_others_converge(process_swarm):
    procs, coordinator, (first, second) = await _swarm(process_swarm, iterations=200,
                                                        tolerance="1e-3")
    await procs.wait_round(2)
    procs.kill(second)
    assert await procs.wait_exit(second) == -9
    assert await procs.wait_exit(coordinator) == 0
    assert await procs.wait_exit(first) == 0
    result = procs.result(coordinator)
    assert result["converged"] and result["final"]["members"] == [1, 2]
    rounds = result["rounds"]
    assert all(r["reports"] >= 2 for r in rounds)  # no survivor's report lost, ever
    after = [r for r in rounds if r["reports"] == 2]
    assert after and all(r["missing"] <= 2 for r in after)
    assert rounds[-1]["missing"] == 0  # the dead robots were dropped from the members
    survivors = procs.result(first)
    assert survivors["counters"]["completed"] == 2


async def test_agents_give_up_when_no_coordinator_comes_back(process_swarm):
    procs = await process_swarm()
    await procs.start_router()
    coordinator = await procs.start_coordinator(*ROBOT, "--iterations", "100000",
                                                "--tolerance", "0", robots=2)
    agents = await procs.start_agents("1-2", *ROBOT, "--join-timeout", "1")
    await procs.wait_round(1)
    procs.kill(coordinator)
    assert await procs.wait_exit(agents, timeout=20) == 3
    assert "the coordinator left and none came back within 1 s" in procs.log(agents)
    report = procs.result(agents)  # its robots' counters are still written
    assert report["robots"] == [1, 2] and report["counters"]["applied"] >= 2


async def test_a_new_coordinator_resumes_the_mission_from_the_swarm(process_swarm):
    procs, coordinator, agents = await _swarm(process_swarm, iterations=30)
    seen = await procs.wait_round(3)
    procs.kill(coordinator)
    assert await procs.wait_exit(coordinator) == -9
    successor = await procs.start_coordinator(*ROBOT, "--iterations", "30", "--tolerance",
                                              "0", robots=4)
    assert await procs.wait_exit(successor) == 0
    result = procs.result(successor)
    # the round and the members came from the swarm: no file of the old one exists
    assert not (procs.log_dir / "coordinator.json").exists()
    assert result["resumed_at"] >= seen["round"]
    first, second = result["rounds"][:2]
    assert first["round"] == result["resumed_at"]
    assert max(first["reports"], second["reports"]) == 4  # back within 2 rounds
    assert result["rounds"][-1]["round"] == 30
    assert [await procs.wait_exit(a) for a in agents] == [0, 0]


async def test_the_nodes_reconnect_after_a_router_restart(process_swarm):
    procs, coordinator, _agents = await _swarm(process_swarm, iterations=60)
    seen = await procs.wait_round(3)
    router = procs.supervisor.children[0]
    procs.kill(router)
    assert await procs.wait_exit(router) == -9
    await procs.drop_observer()
    await procs.start_router()
    after = await procs.wait_round(seen["round"] + 3)
    assert after["members"] == [1, 2, 3, 4]
    assert await procs.wait_exit(coordinator) == 0
    result = procs.result(coordinator)
    assert result["rounds"][-1]["round"] == 60 and result["rounds"][-1]["reports"] == 4


async def test_robots_that_lose_mission_complete_still_finish(process_swarm, tmp_path):
    """On a link that loses half its frames some robots lose MissionComplete: the
    coordinator says it 4 times while robots are members, and a robot that lost every copy
    is ended by its host once the coordinator has gone (another robot there heard the end).
    Every process exits 0; none waits for its join timeout (exit 3) or its stop (130)."""
    link = tmp_path / "half.toml"
    link.write_text('base = "ideal"\n[loss]\nkind = "bernoulli"\np = 0.5\n')
    procs = await process_swarm()
    robots = 32
    coordinator, (agents,) = await procs.start_swarm(
        "--link", str(link), "--strategy", "cptp", robots=robots, processes=1,
        mission=("--iterations", "2", "--tolerance", "0"))
    assert await procs.wait_exit(coordinator) == 0
    assert await procs.wait_exit(agents) == 0
    counters = procs.result(agents)["counters"]
    assert counters["completed"] + counters["completed_by_host"] == robots
    # seeded: some robots lost every copy (or heard nothing of the mission at all), and
    # it was their host that ended them
    assert counters["completed_by_host"] >= 1
