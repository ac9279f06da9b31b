"""A mission of any length runs in bounded memory: after warm-up, what a swarm in one
process allocates grows by less than 1 MB per 1 000 rounds (docs/performance.md, "Memory").

Measured with tracemalloc (Python's own allocations, not RSS: far less noisy), between two
points after warm-up; tracing starts after warm-up and a few rounds pass before the first
point, so the objects a round replaces (the latest reports, positions, states) are in both
points and only what accumulates is left in the difference.
"""

from __future__ import annotations

import gc
import tracemalloc

import pytest

from qswarm_net.swarm import Mission, open_swarm
from qswarm_net.transport import SessionConfig

from testkit import free_port

pytestmark = pytest.mark.asyncio

ROBOTS = 20
WARM_UP = 30  # rounds before tracing starts: sessions, tables and caches are filled
SETTLE = 20  # traced rounds before the first point
ROUNDS = 100  # rounds between the two points
BOUND = 1_000_000
"""Bytes per 1 000 rounds: the target at 100 robots, held here at 20 (the growth that was
fixed, latency samples kept per frame, was some 500 bytes per robot per round)."""


async def _traced_bytes_after(coordinator, k: int) -> int:
    await coordinator.wait_round(k, timeout=60)
    gc.collect()
    return tracemalloc.get_traced_memory()[0]


async def test_a_long_mission_grows_less_than_a_megabyte_per_thousand_rounds():
    swarm_name = "bounded-memory"
    session = SessionConfig(swarm=swarm_name, listen=(f"tcp/127.0.0.1:{free_port()}",))
    mission = Mission.checked(robots=ROBOTS, swarm=swarm_name, seed=1, link="ideal",
                              tolerance=0.0, iterations=WARM_UP + SETTLE + ROUNDS)
    tracing = tracemalloc.is_tracing()  # e.g. python -X tracemalloc: leave it running
    async with open_swarm(mission, session=session) as swarm:
        coordinator = swarm.coordinator
        await coordinator.wait_round(WARM_UP, timeout=60)
        if not tracing:
            tracemalloc.start()
        try:
            first = await _traced_bytes_after(coordinator, WARM_UP + SETTLE)
            last = await _traced_bytes_after(coordinator, WARM_UP + SETTLE + ROUNDS)
        finally:
            if not tracing:
                tracemalloc.stop()
        result = await swarm.run()
    per_thousand = (last - first) * 1000 / ROUNDS
    assert per_thousand < BOUND, (
        f"{per_thousand / 1e6:.2f} MB per 1 000 rounds at {ROBOTS} robots "
        f"({(last - first) / ROUNDS / ROBOTS:.0f} bytes per robot per round)")
    assert len(result.rounds) == WARM_UP + SETTLE + ROUNDS + 1  # all kept, under the cap
