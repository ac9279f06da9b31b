"""Deterministic swarm tests: on the model clock (`qswarm_clock("model")`), a seeded swarm
over a lossy, contended link runs the same rounds twice, frame for frame."""

from __future__ import annotations

import asyncio

import pytest

from qswarm_net.links import VirtualClockLoop

pytestmark = pytest.mark.asyncio

ROUNDS = 4
QUIET_UNTIL_START = {"status_period_s": 0.0, "position_period_s": 0.0}
"""No periodic traffic: the join is wall time, and what robots sent while it lasted would
differ from run to run (docs/testing.md, "Deterministic swarms")."""


async def _rounds(swarm_factory, link: str, time_scale: float, name: str
                  ) -> tuple[list[tuple], dict]:
    # the swarm's name is in the keys that seed each receiver's loss draws: the same name
    swarm = await swarm_factory(robots=6, link=link, seed=7, strategy="cptp", swarm=name,
                                time_scale=time_scale, agent=QUIET_UNTIL_START)
    records = await swarm.run_rounds(ROUNDS + 1)
    rounds = [(r.round, r.reports, r.missing, r.trace_distance, r.modelled_s)
              for r in records]
    return rounds, swarm.stats()["messages"]


@pytest.mark.qswarm_clock("model")
@pytest.mark.parametrize(("link", "time_scale"), [("zigbee", 1.0), ("lora-sf7", 1000.0)])
async def test_a_seeded_swarm_on_a_lossy_link_runs_the_same_rounds_twice(
        swarm_factory, link, time_scale):
    assert isinstance(asyncio.get_running_loop(), VirtualClockLoop)
    name = f"model-clock-{link}"
    first, first_messages = await _rounds(swarm_factory, link, time_scale, name)
    second, second_messages = await _rounds(swarm_factory, link, time_scale, name)
    # the same rounds; times and distances up to rounding (the clock's origin differs)
    assert [r[:3] for r in first] == [r[:3] for r in second]
    assert [x for r in first for x in r[3:]] == pytest.approx(
        [x for r in second for x in r[3:]], rel=1e-9)
    assert first_messages == second_messages
    lost = sum(first_messages["dropped"].values())
    assert lost > 0, first_messages  # the link lost frames, the same ones both times


async def _rounds_and_counts(swarm_factory, link: str, name: str, *, grouped: bool
                             ) -> tuple[list[tuple], dict, dict]:
    swarm = await swarm_factory(robots=6, link=link, seed=11, strategy="cptp", swarm=name,
                                agent=QUIET_UNTIL_START, host=False,
                                session_options={"group_subscriptions": grouped})
    records = await swarm.run_rounds(ROUNDS + 1)
    # the robots' positions as they reported them: the position state's D, distance to target
    rounds = [(r.round, r.reports, r.missing, r.trace_distance, r.modelled_s,
               r.position_distance, r.mean_distance_m) for r in records]
    return rounds, swarm.stats()["messages"], swarm.swarm.hub.intake_counts()


@pytest.mark.qswarm_clock("model")
@pytest.mark.parametrize("link", ["ideal", "zigbee"])
async def test_frames_to_the_own_process_skip_zenoh_and_change_nothing(swarm_factory, link):
    """Neighbours in one process hear each other from the put (key groups) or back through
    Zenoh (a subscriber per key): the same rounds, positions and link losses. One agent a
    robot, so that on `ideal` too each robot hears its neighbours on its own bus (a robots
    host takes its neighbours' frames once for the process)."""
    name = f"local-delivery-{link}"
    via_zenoh = await _rounds_and_counts(swarm_factory, link, name, grouped=False)
    direct = await _rounds_and_counts(swarm_factory, link, name, grouped=True)
    assert [r[:3] for r in direct[0]] == [r[:3] for r in via_zenoh[0]]
    assert [x for r in direct[0] for x in r[3:]] == pytest.approx(
        [x for r in via_zenoh[0] for x in r[3:]], rel=1e-9)
    assert all(None not in r[5:] for r in direct[0])
    assert direct[1] == via_zenoh[1]
    counts = direct[2]
    assert counts["local"] > 0 and counts["remote"] == 0, counts
    assert counts["subscribers"] == 6  # the robots' own update keys; no neighbour's
    assert via_zenoh[2]["local"] == 0  # no key groups: every frame came back through Zenoh
    if link != "ideal":
        assert sum(direct[1]["dropped"].values()) > 0, direct[1]  # the same losses
