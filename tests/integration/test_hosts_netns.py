"""A swarm across hosts: router, coordinator and two agents processes in four network
namespaces, each on its own address of a private subnet joined by a bridge. Skipped, with
the reason, where namespaces cannot be made; the namespaces are removed after each test."""

from __future__ import annotations

import json
import signal

import pytest

from qswarm_net.testing._netns import NamespaceUnavailable, NetworkLab, check_available

pytestmark = pytest.mark.asyncio

ROBOT = ("--link", "ble", "--strategy", "cptp")
LEASE_MS = 1000
SHORT_LEASE = (f'{{transport: {{link: {{tx: {{lease: {LEASE_MS}, keep_alive: 4}}}}}}}}')


@pytest.fixture
def lab():
    try:
        check_available()
    except NamespaceUnavailable as err:
        pytest.skip(f"network namespaces unavailable: {err}")
    lab = NetworkLab()
    try:
        yield lab
    finally:
        lab.close()


async def _hosts_swarm(lab, process_swarm, *, iterations: int, tolerance: str,
                       config: str | None = None):
    router_host, coord_host, a_host, b_host = (lab.add(n) for n in
                                               ("router", "coordinator", "a", "b"))
    procs = await process_swarm(router=router_host.endpoint(), config=config,
                                observer_prefix=coord_host.prefix)
    await procs.start_router(prefix=router_host.prefix)
    coordinator = await procs.start_coordinator(
        *ROBOT, "--iterations", str(iterations), "--tolerance", tolerance, robots=4,
        prefix=coord_host.prefix)
    a = await procs.start_agents("1-2", *ROBOT, prefix=a_host.prefix)
    b = await procs.start_agents("3-4", *ROBOT, prefix=b_host.prefix)
    return procs, coordinator, (a, b), (router_host, coord_host, a_host, b_host)


async def test_a_mission_across_four_hosts_converges(lab, process_swarm):
    procs, coordinator, agents, hosts = await _hosts_swarm(lab, process_swarm, iterations=200,
                                                           tolerance="1e-3")
    assert len({h.address for h in hosts}) == 4
    assert await procs.wait_exit(coordinator) == 0
    result = procs.result(coordinator)
    assert result["converged"] and result["final"]["members"] == [1, 2, 3, 4]
    assert result["config"]["endpoints"] == [hosts[0].endpoint()]
    assert all(r["reports"] == 4 for r in result["rounds"])
    assert result["round_trip_ms"]["count"] >= 4 * (len(result["rounds"]) - 1)
    assert [await procs.wait_exit(a) for a in agents] == [0, 0]


async def test_a_partitioned_host_rejoins_and_reports_again(lab, process_swarm):
    procs, coordinator, _agents, hosts = await _hosts_swarm(
        lab, process_swarm, iterations=100000, tolerance="0", config=SHORT_LEASE)
    b_host = hosts[3]
    seen = await procs.wait_round(2)
    assert seen["members"] == [1, 2, 3, 4]
    lab.cut(b_host)
    try:
        # longer than the lease: the coordinator drops robots 3 and 4
        gone = await procs.wait_members([1, 2], after=seen["round"])
    finally:
        lab.mend(b_host)
    back = await procs.wait_members([1, 2, 3, 4], after=gone["round"])
    # they report again: a later round has every robot's report
    later = await procs.wait_round(back["round"] + 3)
    procs.kill(coordinator, 2)  # SIGINT: the coordinator writes its result and ends
    assert await procs.wait_exit(coordinator) == 130
    rounds = {r["round"]: r for r in procs.result(coordinator)["rounds"]}
    assert any(r["reports"] == 2 for r in rounds.values())
    assert max(rounds) >= later["round"]
    assert rounds[later["round"]]["reports"] == 4


async def test_a_router_per_site(lab, process_swarm):
    """Two sites, each with its router; the second router connects to the first. The
    coordinator is a client of site A's router, the robots of site B's."""
    router_a, router_b, coord_host, robots_host = (lab.add(n) for n in
                                                   ("router-a", "router-b", "coord", "robots"))
    procs = await process_swarm(router=router_a.endpoint(), observer_prefix=coord_host.prefix)
    await procs.start_router(prefix=router_a.prefix)
    await procs.start_router("-e", router_a.endpoint(), listen=router_b.endpoint(),
                             prefix=router_b.prefix)
    coordinator = await procs.start_coordinator(
        *ROBOT, "--iterations", "200", "--tolerance", "1e-3", robots=4, prefix=coord_host.prefix)
    agents = await procs.start_agents("1-4", *ROBOT, connect=[router_b.endpoint()],
                                      prefix=robots_host.prefix)
    assert await procs.wait_exit(coordinator) == 0
    result = procs.result(coordinator)
    assert result["converged"] and result["final"]["members"] == [1, 2, 3, 4]
    assert await procs.wait_exit(agents) == 0


async def test_one_radio_channel_for_robots_on_several_hosts(lab, process_swarm, tmp_path):
    """ZigBee robots on two hosts, the coordinator on a third and the channel service on a
    fourth share one channel: every node's frames go through the one service. (Without
    ZigBee's receiver losses: what is checked is the channel, not the end of a mission on a
    lossy link, which tests/integration/test_coordinator_loop.py covers.)"""
    link = tmp_path / "zigbee-clean.toml"
    link.write_text('base = "zigbee"\n\n[loss]\nkind = "none"\n')
    router_host, channel_host, coord_host, a_host, b_host = (
        lab.add(n) for n in ("router", "channel", "coordinator", "a", "b"))
    procs = await process_swarm(router=router_host.endpoint(),
                                observer_prefix=coord_host.prefix)
    await procs.start_router(prefix=router_host.prefix)
    out = procs.log_dir / "channel.json"
    channel = await procs.supervisor.start(
        "channel", "channel", ["channel", "--link", str(link), "--json", str(out),
                               "--swarm", procs.swarm, "-e", router_host.endpoint()],
        prefix=channel_host.prefix)
    await procs.supervisor.wait_log(channel, "channel of swarm", procs.timeout)
    zigbee = ("--link", str(link), "--strategy", "cptp")
    coordinator = await procs.start_coordinator(
        *zigbee, "--channel", "shared", "--iterations", "5", "--tolerance", "0", robots=4,
        prefix=coord_host.prefix)
    agents = [await procs.start_agents("1-2", *zigbee, prefix=a_host.prefix),
              await procs.start_agents("3-4", *zigbee, prefix=b_host.prefix)]
    assert await procs.wait_exit(coordinator) == 0
    assert [await procs.wait_exit(a) for a in agents] == [0, 0]
    procs.kill(channel, signal.SIGINT)
    assert await procs.wait_exit(channel) == 130
    report = json.loads(out.read_text())
    result = procs.result(coordinator)
    link = result["link_stats"]
    assert report["senders"] == 5 and len(report["clients"]) == 3  # 4 robots, coordinator
    assert report["late"] == 0 and report["malformed"] == 0
    agents_stats = [json.loads(a.json.read_text())["link_stats"] for a in agents]
    sent = link["frames_sent"] + sum(s["frames_sent"] for s in agents_stats)
    assert report["link_stats"]["frames_sent"] == sent > 0
