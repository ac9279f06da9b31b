"""SwarmHandle over real Zenoh on loopback: teardown, isolation, waits and their errors."""

from __future__ import annotations

import time

import pytest

from protocol import Encoding, StateReport, encode, keys
from qswarm_net.errors import ConfigError, TransportError
from qswarm_net.swarm import Mission, run_swarm
from qswarm_net.testing import (
    LeakCheck,
    SwarmHandle,
    SwarmTimeoutError,
    free_endpoint,
    unique_swarm_name,
    warm_up_zenoh,
)
from qswarm_net.transport import SessionConfig

pytestmark = [pytest.mark.asyncio, pytest.mark.timeout(60)]

GARBAGE = b"\xc1 not a frame"  # 0xc1 is the one byte msgpack never uses


@pytest.fixture(scope="module", autouse=True)
def zenoh_runtime() -> None:
    """Zenoh's process-wide runtime exists before anything is counted (see _leaks.py)."""
    warm_up_zenoh()


def malformed(handle: SwarmHandle) -> int:
    return handle.stats()["messages"]["rejected_by_cause"].get("malformed", 0)


@pytest.mark.parametrize(("topology", "sessions"), [("one-session", 1), ("clients", 1 + 1 + 3 + 1)])
async def test_teardown_leaves_no_thread_task_fd_or_session(topology, sessions):
    async with LeakCheck(timeout=5.0) as check:
        async with SwarmHandle(3, link="zigbee", time_scale=20.0, seed=4,
                               topology=topology) as swarm:
            await swarm.run_rounds(2)
            swarm.kill(2)
            joiner = await swarm.add_agent()
            await swarm.wait_until(lambda: joiner.config.robot_id in swarm.coordinator.members(),
                                   what="the late joiner to be a member")
            await swarm.run_rounds(1)
            assert not swarm.coordinator.done.is_set()  # closing mid-mission must not hang
        # one hub, plus (clients) a session per node: coordinator, 3 robots, the joiner
        assert len(swarm.sessions) == sessions
        check.track(*swarm.sessions)
    assert all(session.closed for session in swarm.sessions)


async def test_two_handles_do_not_hear_each_other():
    async with SwarmHandle(2, seed=1) as small, SwarmHandle(4, seed=1) as large:
        assert small.name != large.name and small.endpoint != large.endpoint
        await small.run_rounds(2)
        await large.run_rounds(2)
        before_large = large.stats()["messages"]["rejected_by_cause"]

        for _ in range(3):
            small.inject(GARBAGE, "quantum/1")
        await small.wait_until(lambda: malformed(small) >= 3, what="3 malformed frames")
        await large.run_rounds(2)  # time for a stray frame to arrive, had it leaked

        assert large.stats()["messages"]["rejected_by_cause"] == before_large
        assert sorted(small.coordinator.members()) == [1, 2] == sorted(small.agents)
        assert sorted(large.coordinator.members()) == [1, 2, 3, 4] == sorted(large.agents)
        assert all(r.reports + r.missing == 2 for r in small.rounds)
        assert all(r.reports + r.missing == 4 for r in large.rounds)


async def test_a_failing_wait_converged_reports_the_last_distances():
    # 0.3 s of ZigBee rounds bring D_k to about 1e-2, orders of magnitude above 1e-9.
    async with SwarmHandle(3, link="zigbee", time_scale=20.0, seed=2) as swarm:
        await swarm.run_rounds(3)
        with pytest.raises(SwarmTimeoutError) as info:
            await swarm.wait_converged(1e-9, 0.3)
        err = info.value
        assert isinstance(err, TimeoutError) and not err.mission_ended
        assert err.timeout_s == pytest.approx(0.3)
        assert 3 <= len(err.distances) <= err.rounds <= len(swarm.rounds)
        rounds = [k for k, _ in err.distances]
        assert rounds == list(range(err.rounds - len(rounds), err.rounds))  # the newest ones
        for k, distance in err.distances:
            assert distance == swarm.rounds[k].trace_distance >= 1e-9
            assert f"D_{k}={distance:.4g}" in str(err)
        assert "D < 1e-09" in str(err)


async def test_waits_end_at_once_when_the_mission_ends():
    async with SwarmHandle(2, seed=3, iterations=3) as swarm:
        with pytest.raises(SwarmTimeoutError) as info:
            await swarm.wait_converged(1e-12, 30.0)
        # the coordinator stops once round k reaches the limit: rounds 0..3
        assert info.value.mission_ended and info.value.rounds == 4 == len(swarm.rounds)
        with pytest.raises(SwarmTimeoutError, match="mission ended"):
            await swarm.run_rounds(1, timeout=30.0)


async def test_run_rounds_returns_the_next_k_records_in_order():
    async with SwarmHandle(3, link="zigbee", time_scale=20.0, seed=5) as swarm:
        first = await swarm.run_rounds(2)
        more = await swarm.run_rounds(3)
        assert [r.round for r in more] == list(range(more[0].round, more[0].round + 3))
        assert more[0].round > first[-1].round
        assert more == swarm.rounds[more[0].round : more[0].round + 3]
        assert await swarm.run_rounds(0) == []


async def test_wait_converged_returns_the_first_round_below_the_tolerance():
    async with SwarmHandle(4, seed=6) as swarm:
        record = await swarm.wait_converged(0.05, 30.0, since=0)
        assert record.trace_distance < 0.05
        assert all(r.trace_distance >= 0.05 for r in swarm.rounds[: record.round])


async def test_stats_have_the_shape_of_the_run_json():
    name = unique_swarm_name()
    mission = Mission.checked(robots=2, link="ideal", iterations=2, swarm=name)
    session = SessionConfig(swarm=name, listen=(free_endpoint(),))
    reference = (await run_swarm(mission, session=session)).as_dict()
    async with SwarmHandle(2) as swarm:
        await swarm.run_rounds(2)
        stats = swarm.stats()
    assert set(stats) == {"messages", "rejected_input", "membership", "latency_ms"}
    assert set(stats["messages"]) == set(reference["messages"])
    assert stats["rejected_input"].keys() == reference["rejected_input"].keys()
    for who in ("bus", "coordinator", "robots"):
        assert set(stats["rejected_input"][who]) == set(reference["rejected_input"][who])
    assert stats["messages"]["sent"] > 0 and stats["messages"]["rejected"] == 0
    assert stats["rejected_input"]["total"] == 0
    assert set(stats["latency_ms"]) <= set(stats["messages"]["delivered_by_family"])


async def test_inject_takes_full_keys_and_refuses_other_swarms():
    async with SwarmHandle(2) as swarm:
        swarm.inject(GARBAGE, keys.robot_key(swarm.name, "quantum", 2))
        await swarm.wait_until(lambda: malformed(swarm) >= 1, what="the malformed frame")
        with pytest.raises(ConfigError) as info:
            swarm.inject(GARBAGE, keys.robot_key("another-swarm", "quantum", 2))
        assert info.value.field == "key"


async def test_an_endpoint_in_use_is_a_transport_error_and_leaves_nothing_open():
    async with SwarmHandle(1) as first:
        second = SwarmHandle(1, endpoint=first.endpoint)
        with pytest.raises(TransportError):
            await second.start()
        assert second.sessions == []
        await second.aclose()


async def test_a_well_formed_report_from_a_stranger_is_counted_not_used():
    async with SwarmHandle(2, encoding="plane+s") as swarm:
        await swarm.run_rounds(1)
        report = StateReport(0, Encoding.PLANE_S, swarm.coordinator.target_psi, 1.0, 1.0, 0.0)
        swarm.inject(encode(report, 99, 0, time.time_ns()), "quantum/99")
        await swarm.wait_until(lambda: swarm.coordinator.counters["non_member"] >= 1,
                               what="the stranger's report to be refused")
        assert 99 not in swarm.coordinator.members()
        assert malformed(swarm) == 0


async def test_a_robot_killed_with_a_lease_is_missing_before_it_leaves(tmp_path):
    steady = tmp_path / "steady.toml"  # a link with a deadline: 5 ms latency, no loss
    steady.write_text('[latency]\nkind = "constant"\nvalue_s = 0.005\n')
    async with SwarmHandle(3, seed=7, link=str(steady)) as swarm:
        await swarm.run_rounds(1)
        swarm.kill(2, lease_s=1.5)
        assert 2 not in swarm.agents and 2 in swarm.coordinator.members()
        # The round under way may hold robot 2's last report; the next one cannot.
        _, record = await swarm.run_rounds(2)
        assert record.missing == 1 and 2 in swarm.coordinator.members()
        await swarm.wait_until(lambda: 2 not in swarm.coordinator.members(), timeout=10.0,
                               what="the lease to expire")
        with pytest.raises(ConfigError):
            swarm.kill(2)  # no such agent any more


async def test_on_the_ideal_link_a_robot_killed_with_a_lease_is_waited_for_until_it_leaves():
    """Nothing is lost on the ideal link, so a member that goes silent is only late: the
    round waits for it until its token goes, and no round counts it missing."""
    async with SwarmHandle(3, seed=7) as swarm:
        await swarm.run_rounds(1)
        swarm.kill(2, lease_s=1.5)
        assert 2 in swarm.coordinator.members()
        _, record = await swarm.run_rounds(2)
        assert 2 not in swarm.coordinator.members()
        assert record.missing == 0 and record.reports == 2
        assert all(r.missing == 0 for r in swarm.rounds)


async def test_after_close_the_record_stays_readable_and_the_swarm_is_unreachable():
    async with SwarmHandle(2, seed=8) as swarm:
        await swarm.run_rounds(2)
    finished = len(swarm.rounds)
    assert finished >= 2 and swarm.stats()["messages"]["sent"] > 0
    with pytest.raises(TransportError):
        swarm.inject(GARBAGE, "quantum/1")
    assert len(swarm.rounds) == finished
