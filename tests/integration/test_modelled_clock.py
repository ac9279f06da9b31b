"""One modelled clock: a round lasts its link time plus the robots' motion step, and the
periodic messages and the battery follow that clock, paced or not."""

from __future__ import annotations

import itertools
from collections import Counter, defaultdict

import numpy as np
import pytest

from protocol import PositionUpdate, StatusUpdate
from qswarm_net.recording import read_recording
from qswarm_net.swarm import Mission, open_swarm
from qswarm_net.transport import SessionConfig

from testkit import free_port

pytestmark = pytest.mark.asyncio

_names = itertools.count()
ROBOTS = 3
ROUNDS = 5  # mixing updates, so five motion steps of 1 s


def _config(**overrides) -> dict:
    """`open_swarm`'s arguments: a mission on its own loopback port and swarm name."""
    swarm = f"clock{next(_names)}"
    session = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    options = dict(robots=ROBOTS, swarm=swarm, seed=3, iterations=ROUNDS, tolerance=0.0,
                   step=1.0, agent={"status_period_s": 1.0, "position_period_s": 1.0})
    options.update(overrides)
    return {"mission": Mission.checked(**options), "session": session}


DRAIN_PER_S = 0.01


async def _run_recorded(config: dict, path):
    """The result, and per robot: the motion time its clock skipped and the charge it used
    for time alone (driving drains nothing here)."""
    # one RobotAgent per robot (host=False): the test reads and sets each one's own state
    async with open_swarm(**config, record=path, host=False) as swarm:
        for agent in swarm.agents.values():
            agent.state.battery.drain_per_m = 0.0
            agent.state.battery.drain_per_s = DRAIN_PER_S
        result = await swarm.run()
        clocks = {i: (a.state.steps.skipped_s, 1.0 - a.state.battery.level)
                  for i, a in swarm.agents.items()}
    return result, clocks


def _periodic(path) -> tuple[Counter, dict[int, list[int]]]:
    positions: Counter = Counter()
    position_times: dict[int, list[int]] = defaultdict(list)
    statuses: Counter = Counter()
    for rec in read_recording(path):
        message = rec.envelope.message
        if isinstance(message, PositionUpdate):
            positions[rec.envelope.sender] += 1
            position_times[rec.envelope.sender].append(rec.publish_time)
        elif isinstance(message, StatusUpdate):
            statuses[rec.envelope.sender] += 1
    return positions, position_times, statuses


async def test_an_unpaced_mission_counts_its_steps_on_the_modelled_clock(tmp_path):
    path = tmp_path / "fast.mcap"
    result, clocks = await _run_recorded(_config(), path)

    assert len(result.rounds) == ROUNDS + 1
    link_time = sum(r["wall_s"] for r in result.rounds)  # ideal link, time scale 1
    assert result.modelled_s == pytest.approx(ROUNDS * 1.0 + link_time, abs=1e-6)
    assert result.wall_s < ROUNDS * 1.0  # the steps took no wall time
    positions, times, statuses = _periodic(path)
    assert set(positions) == set(range(1, ROBOTS + 1))
    round_wall = float(np.mean([r["wall_s"] for r in result.rounds[1:]]))
    for robot in range(1, ROBOTS + 1):
        # one per modelled second: about one per step (the phase decides the edges)
        assert ROUNDS - 2 <= positions[robot] <= ROUNDS + 1, positions
        assert statuses[robot] >= ROUNDS - 2, statuses
        # each step's second is counted over a round's wall time: about one a round, not
        # several at one wake-up (a round shorter than the one before catches up at once)
        gaps = np.diff(sorted(times[robot])) / 1e9
        assert np.median(gaps) > 0.3 * round_wall, (gaps, round_wall)
    for skipped, used in clocks.values():
        assert skipped == ROUNDS * 1.0  # the robot's clock holds its five steps
        # and the battery drained for them, up to the last one (being counted at the end)
        assert (ROUNDS - 1) * DRAIN_PER_S <= used <= (ROUNDS + result.wall_s + 1) * DRAIN_PER_S


async def test_a_paced_mission_takes_its_steps_in_wall_time(tmp_path):
    path = tmp_path / "paced.mcap"
    scale = 10.0
    result, clocks = await _run_recorded(_config(pace=True, time_scale=scale), path)

    step_wall = 1.0 / scale
    for record in result.rounds[1:]:
        assert record["wall_s"] >= step_wall  # each round waited for the step
        assert record["modelled_s"] == pytest.approx(record["wall_s"] * scale)
    assert result.modelled_s >= ROUNDS * 1.0
    positions, times, _ = _periodic(path)
    for robot in range(1, ROBOTS + 1):
        assert ROUNDS - 1 <= positions[robot] <= ROUNDS + 2, positions
        gaps = np.diff(sorted(times[robot])) / 1e9
        # spread over the steps, one a period (1 modelled s = 0.1 s here), never a burst
        assert gaps.min() > 0.5 * step_wall, gaps
    for skipped, used in clocks.values():
        assert skipped == 0.0  # paced, the wall clock covers the steps: no jumps
        # drained up to its last step: the four steps before it took their wall time
        assert used >= (ROUNDS - 1) * DRAIN_PER_S
