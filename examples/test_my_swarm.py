"""Integration tests of a swarm over a simulated ZigBee radio, with the `qswarm` plugin.

Copy this file anywhere qswarm-net is installed with its test extras
(`pip install 'qswarm-net[testing]'`) and run `pytest`: the plugin is loaded automatically
and gives the `swarm_factory` fixture. Each test starts its own swarm (a coordinator and N
robot agents on a private loopback endpoint) and tears it down afterwards.

`time_scale=10` runs the ZigBee link ten times faster than real time, which keeps each
test to a second or two; the trace distance D_k between the swarm's density matrix and
the target state is what "converged" means (docs/testing.md).
"""

from __future__ import annotations

import pytest

ZIGBEE = {"link": "zigbee", "strategy": "cptp", "time_scale": 10.0}
TOLERANCE = 0.05


@pytest.mark.asyncio
async def test_swarm_converges_over_zigbee(swarm_factory):
    swarm = await swarm_factory(robots=4, seed=1, **ZIGBEE)

    record = await swarm.wait_converged(TOLERANCE, timeout=30.0)

    assert record.trace_distance < TOLERANCE
    assert record.trace_distance < swarm.rounds[0].trace_distance
    assert swarm.stats()["messages"]["delivered"] > 0


@pytest.mark.asyncio
async def test_swarm_survives_losing_a_robot(swarm_factory):
    swarm = await swarm_factory(robots=5, seed=2, **ZIGBEE)
    await swarm.run_rounds(2)

    swarm.kill(3)  # a crash: no goodbye, its liveliness token simply goes
    await swarm.wait_until(lambda: 3 not in swarm.coordinator.members(), timeout=5.0,
                           what="robot 3 to leave the membership")
    after = await swarm.run_rounds(2)

    # The coordinator expects only the four survivors now, and still converges.
    assert all(r.reports + r.missing == 4 for r in after)
    assert sorted(swarm.coordinator.members()) == [1, 2, 4, 5]
    await swarm.wait_converged(TOLERANCE, timeout=30.0)


@pytest.mark.asyncio
async def test_garbage_frame_is_rejected(swarm_factory):
    swarm = await swarm_factory(robots=3, seed=3, **ZIGBEE)
    await swarm.run_rounds(1)
    malformed = swarm.stats()["messages"]["rejected_by_cause"].get("malformed", 0)

    # Not a frame at all, sent where robot 2's state reports go. The simulated radio may
    # lose a frame on the way, as it may lose any, and ZigBee's losses come in bursts
    # (Gilbert-Elliott: a bad spell lasts 1/r = 3.3 frames on average), so send enough
    # that a whole burst cannot swallow them (all 30 lost: about 0.7**30 = 2e-5).
    for _ in range(30):
        swarm.inject(b"\xc1 definitely not msgpack", "quantum/2")
    await swarm.wait_until(
        lambda: swarm.stats()["messages"]["rejected_by_cause"].get("malformed", 0) > malformed,
        timeout=5.0, what="the garbage to be rejected",
    )

    # Rejected and counted, never raised: the mission goes on with every robot.
    await swarm.run_rounds(2)
    assert sorted(swarm.coordinator.members()) == [1, 2, 3]
