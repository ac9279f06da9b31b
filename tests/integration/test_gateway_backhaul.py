"""Gateway mode over a lossy radio, on the model clock: the robots reach their gateway over
the radio, the gateways reach the coordinator over the backhaul (ethernet by default), and
each gateway sends before the coordinator's deadline, also when the radio lost the frame
that began the round, so that no site's partial is lost or late."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.asyncio

QUIET_UNTIL_START = {"status_period_s": 0.0, "position_period_s": 0.0}
"""No periodic traffic (docs/testing.md, "Deterministic swarms")."""


@pytest.mark.qswarm_clock("model")
@pytest.mark.parametrize(("link", "time_scale"), [("zigbee", 1.0), ("lora-sf7", 1000.0)])
async def test_no_sites_partial_is_lost_or_late_over_the_backhaul(
        swarm_factory, link, time_scale):
    # the swarm's name is in the keys that seed each receiver's loss draws: a fixed one
    swarm = await swarm_factory(robots=8, gateways=2, link=link, seed=7, strategy="cptp",
                                time_scale=time_scale, agent=QUIET_UNTIL_START,
                                swarm=f"backhaul-{link}")
    records = await swarm.run_rounds(4)
    assert all(r.partials >= 1 and r.reports > 0 for r in records), records
    # no site's partial was lost on the way, nor came after the coordinator's deadline (a
    # site whose robots' reports were all lost on the radio has none to send)
    counters = swarm.coordinator.counters
    assert not counters["partial_stale"] and not counters["partial_overlap"]
    for gateway in swarm.swarm.gateways:
        assert gateway.counters["partials"] >= 3 and not gateway.counters["partial_dropped"]
        assert gateway.backhaul is not gateway.bus  # a bus of its own behind the gateway
        assert gateway.backhaul.link.name == "ethernet"
