"""Gateway mode over a lossy radio, on the model clock: the robots reach their gateway over
the radio, the gateways reach the coordinator over the backhaul (ethernet by default), and
each gateway sends before the coordinator's deadline, so that every site's partial is
summed every round."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.asyncio

QUIET_UNTIL_START = {"status_period_s": 0.0, "position_period_s": 0.0}
"""No periodic traffic (docs/testing.md, "Deterministic swarms")."""


@pytest.mark.qswarm_clock("model")
@pytest.mark.parametrize(("link", "time_scale"), [("zigbee", 1.0), ("lora-sf7", 1000.0)])
async def test_every_sites_partial_is_summed_every_round_over_the_backhaul(
        swarm_factory, link, time_scale):
    swarm = await swarm_factory(robots=8, gateways=2, link=link, seed=7, strategy="cptp",
                                time_scale=time_scale, agent=QUIET_UNTIL_START)
    records = await swarm.run_rounds(4)
    assert [r.partials for r in records] == [2] * 4
    assert all(r.reports > 0 for r in records)
    for gateway in swarm.swarm.gateways:
        assert gateway.counters["partials"] >= 4 and not gateway.counters["partial_dropped"]
        assert gateway.backhaul is not gateway.bus  # a bus of its own behind the gateway
        assert gateway.backhaul.link.name == "ethernet"
    assert not swarm.coordinator.counters["partial_stale"]
