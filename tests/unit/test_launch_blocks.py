"""How launch deals robots to processes: by neighbourhood, so that radio neighbours share
a process and their frames never leave it."""

from __future__ import annotations

import pytest

from qswarm_net.swarm import ring_neighbours, split_ids


def _pairs(robots: int, k: int) -> set[frozenset[int]]:
    ids = range(1, robots + 1)
    return {frozenset((i, j)) for i in ids for j in ring_neighbours(i, ids, k)}


def _share_inside(blocks: list[tuple[int, ...]], pairs: set[frozenset[int]]) -> float:
    home = {robot: n for n, block in enumerate(blocks) for robot in block}
    inside = sum(1 for pair in pairs if len({home[robot] for robot in pair}) == 1)
    return inside / len(pairs)


@pytest.mark.parametrize(("robots", "processes", "k"), [(1000, 4, 6), (1000, 8, 6),
                                                       (2000, 8, 6), (999, 7, 4)])
def test_launch_keeps_all_but_the_pairs_across_block_ends_in_one_process(robots, processes, k):
    blocks = split_ids(robots, processes)
    assert sorted(r for block in blocks for r in block) == list(range(1, robots + 1))
    pairs = _pairs(robots, k)
    assert len(pairs) == robots * k // 2
    # a ring cut into P arcs loses, at each of the P cuts, the pairs at distance d <= k/2
    # that straddle it: d of them for each d
    cut = processes * sum(range(1, k // 2 + 1))
    assert _share_inside(blocks, pairs) == pytest.approx(1 - cut / len(pairs))
    assert _share_inside(blocks, pairs) > 0.98


def test_robots_dealt_round_robin_would_share_no_neighbour_pair():
    # the measure can tell a bad assignment: a robot's ring neighbours are all elsewhere
    robots, processes, k = 1000, 4, 2
    dealt = [tuple(range(1 + n, robots + 1, processes)) for n in range(processes)]
    assert _share_inside(dealt, _pairs(robots, k)) == 0.0
    assert _share_inside(split_ids(robots, processes), _pairs(robots, k)) > 0.99
