"""Robot motion: arena and speed bounds, consensus, CPTP steps, separation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qswarm_net.errors import ConfigError
from robot_agent.motion import (
    bound_step,
    consensus_delta,
    plan_rows,
    plan_step,
    plan_xy,
    rule_xy,
    separation_delta,
    settle_xy,
    target_point,
)

ARENA = np.array([10.0, 6.0])
coord = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(0.0, 10.0), y=st.floats(0.0, 6.0), dx=coord, dy=coord,
    max_step=st.floats(0.0, 5.0),
)
def test_bound_step_respects_speed_and_arena(x, y, dx, dy, max_step):
    start = np.array([x, y])
    out = bound_step(start, start + np.array([dx, dy]), max_step=max_step, arena=ARENA)
    assert np.hypot(*(out - start)) <= max_step + 1e-9
    assert 0.0 <= out[0] <= ARENA[0] and 0.0 <= out[1] <= ARENA[1]


def test_bound_step_keeps_a_short_step_and_shortens_a_long_one():
    start = np.array([5.0, 3.0])
    assert np.allclose(bound_step(start, [5.3, 3.4], max_step=1.0, arena=ARENA), [5.3, 3.4])
    out = bound_step(start, [8.0, 7.0], max_step=1.0, arena=ARENA)  # direction (3, 4)/5
    assert np.allclose(out, [5.6, 3.8])


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(0.0, 10.0), y=st.floats(0.0, 6.0), tx=coord, ty=coord,
    strategy=st.sampled_from(["hybrid", "cptp", "pure-cptp"]),
    others=st.lists(st.tuples(st.floats(0, 10), st.floats(0, 6)), max_size=5),
)
def test_plan_step_is_bounded_for_every_strategy(x, y, tx, ty, strategy, others):
    pts = np.array(others, dtype=float).reshape(-1, 2)
    out = plan_step(
        [x, y], strategy=strategy, attractor=[tx, ty], beta=0.7, attraction=0.4,
        neighbours=pts, intents=pts, min_separation=0.5, max_step=0.75, arena=ARENA,
    )
    assert np.hypot(out[0] - x, out[1] - y) <= 0.75 + 1e-9
    assert 0.0 <= out[0] <= ARENA[0] and 0.0 <= out[1] <= ARENA[1]


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(0.0, 10.0), y=st.floats(0.0, 6.0), tx=coord, ty=coord,
    strategy=st.sampled_from(["hybrid", "cptp", "pure-cptp"]),
    others=st.lists(st.tuples(st.floats(0, 10), st.floats(0, 6)), max_size=5),
)
def test_a_plan_is_its_rule_then_separation_and_bounds(x, y, tx, ty, strategy, others):
    # a robot's own plan hook sits between the two halves: what it returns is settled alike
    rule = dict(strategy=strategy, attractor=(tx, ty), beta=0.7, attraction=0.4,
                neighbours=others)
    settle = dict(intents=others, min_separation=0.5, max_step=0.75, arena=(10.0, 6.0))
    dx, dy = rule_xy(x, y, **rule)
    assert plan_xy(x, y, **rule, **settle) == settle_xy(x, y, dx, dy, **settle)


def test_settling_keeps_a_robot_s_own_plan_apart_from_a_neighbour_s_waypoint():
    # a plan straight onto a waypoint a neighbour announced is pushed back to min_separation
    x, y = settle_xy(0.0, 0.0, 2.0, 0.0, intents=[(2.0, 0.0)], min_separation=0.5,
                     max_step=5.0, arena=(10.0, 6.0), tie_angle=math.pi)
    assert (x, y) == pytest.approx((1.5, 0.0))


def _spread(points: np.ndarray) -> float:
    return float(np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean()))


@pytest.mark.parametrize("beta", [0.1, 0.3, 0.5])
def test_consensus_over_everyone_contracts_the_spread_by_the_closed_form(beta):
    # With uniform weights over the N - 1 others, x_i' - m = (x_i - m) (1 - beta N / (N - 1)),
    # m the (conserved) mean: the spread shrinks by exactly |1 - beta N / (N - 1)|.
    rng = np.random.default_rng(11)
    n = 7
    pts = rng.uniform(0, 10, (n, 2))
    mean = pts.mean(axis=0)
    factor = abs(1.0 - beta * n / (n - 1))
    for _ in range(5):
        before = _spread(pts)
        pts = np.array([
            p + consensus_delta(p, np.delete(pts, i, axis=0), beta) for i, p in enumerate(pts)
        ])
        assert _spread(pts) == pytest.approx(before * factor, rel=1e-9)
        assert np.allclose(pts.mean(axis=0), mean)


def test_consensus_on_a_ring_contracts_the_spread():
    # Each robot hears its two ring neighbours only; the graph is connected, so the spread
    # falls every round (beta < 1/2 keeps the ring's update a contraction).
    rng = np.random.default_rng(5)
    n = 12
    pts = rng.uniform(0, 10, (n, 2))
    spreads = [_spread(pts)]
    for _ in range(60):  # slowest mode: 1 - 0.3 (1 - cos(2 pi / 12)) = 0.96 per round
        pts = np.array([
            p + consensus_delta(p, pts[[(i - 1) % n, (i + 1) % n]], 0.3) for i, p in enumerate(pts)
        ])
        spreads.append(_spread(pts))
    assert all(b < a for a, b in itertools.pairwise(spreads))
    assert spreads[-1] < 0.2 * spreads[0]


def test_consensus_without_neighbours_does_not_move():
    assert np.array_equal(consensus_delta([1.0, 2.0], np.zeros((0, 2)), 0.5), [0.0, 0.0])


@pytest.mark.parametrize("beta", [0.0, 0.25, 1.0])
def test_cptp_motion_shrinks_the_distance_to_the_target_by_one_minus_beta(beta):
    start, target = np.array([1.0, 2.0]), np.array([7.0, 10.0])
    out = target_point(start, target, beta)
    assert np.linalg.norm(out - target) == pytest.approx((1 - beta) * 10.0)


def test_pure_cptp_with_beta_one_lands_on_the_target_when_speed_allows():
    out = plan_step(
        [1.0, 1.0], strategy="pure-cptp", attractor=[4.0, 5.0], beta=1.0, attraction=0.0,
        neighbours=np.zeros((0, 2)), intents=np.zeros((0, 2)), min_separation=0.3,
        max_step=5.0, arena=ARENA,
    )
    assert np.allclose(out, [4.0, 5.0])


def test_hybrid_adds_consensus_and_attraction():
    p, cloud = np.array([2.0, 2.0]), np.array([6.0, 2.0])
    others = np.array([[4.0, 2.0], [2.0, 4.0]])
    out = plan_step(
        p, strategy="hybrid", attractor=cloud, beta=0.5, attraction=0.25, neighbours=others,
        intents=np.zeros((0, 2)), min_separation=0.0, max_step=10.0, arena=ARENA,
    )
    # 0.5 * (mean(others) - p) = (0.5, 0.5); 0.25 * (cloud - p) = (1, 0).
    assert np.allclose(out, [3.5, 2.5])


def test_separation_pushes_a_close_intent_back_to_the_minimum_distance():
    me, other = np.array([5.0, 5.0]), np.array([[5.1, 5.0]])
    push = separation_delta(me, other, 0.3)
    assert np.allclose(push, [-0.2, 0.0])
    assert np.linalg.norm(me + push - other[0]) == pytest.approx(0.3)


def test_separation_ignores_far_intents_and_parts_coincident_robots():
    me = np.array([5.0, 5.0])
    assert np.array_equal(separation_delta(me, [[6.0, 5.0]], 0.3), [0.0, 0.0])
    a = separation_delta(me, [me], 0.3, tie_angle=0.0)
    b = separation_delta(me, [me], 0.3, tie_angle=math.pi / 2)
    assert np.allclose(a, [0.3, 0.0]) and np.allclose(b, [0.0, 0.3])


def test_plan_step_moves_two_close_robots_apart():
    a, b = np.array([5.0, 5.0]), np.array([5.1, 5.0])
    common = dict(strategy="cptp", beta=0.0, attraction=0.0, neighbours=np.zeros((0, 2)),
                  min_separation=0.5, max_step=1.0, arena=ARENA)
    new_a = plan_step(a, attractor=a, intents=[b], **common)
    new_b = plan_step(b, attractor=b, intents=[a], **common)
    assert np.linalg.norm(new_a - new_b) > np.linalg.norm(a - b)
    assert np.linalg.norm(new_a - b) == pytest.approx(0.5)


def test_unknown_strategy_names_the_field():
    with pytest.raises(ConfigError) as err:
        plan_step([0, 0], strategy="teleport", attractor=[1, 1], beta=0.5, attraction=0.0,
                  neighbours=[], intents=[], min_separation=0.0, max_step=1.0, arena=ARENA)
    assert err.value.field == "strategy" and "hybrid" in err.value.reason


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(0.0, 10.0), y=st.floats(0.0, 6.0), tx=coord, ty=coord,
    strategy=st.sampled_from(["hybrid", "cptp", "pure-cptp"]),
    heard=st.lists(st.tuples(st.floats(0, 10), st.floats(0, 6)), max_size=12),
    intents=st.lists(st.tuples(st.floats(0, 10), st.floats(0, 6)), max_size=12),
    beta=st.floats(0.0, 1.0), attraction=st.floats(0.0, 1.0),
    min_separation=st.floats(0.0, 3.0), max_step=st.floats(0.0, 5.0),
    tie_angle=st.floats(0.0, 2 * math.pi),
)
def test_the_float_planner_is_the_numpy_functions_composed(
        x, y, tx, ty, strategy, heard, intents, beta, attraction, min_separation, max_step,
        tie_angle):
    if intents and heard:
        intents = [*intents, (x, y)]  # a waypoint right on the robot: the tie direction
    p, a = np.array([x, y]), np.array([tx, ty])
    pts = np.array(heard, dtype=float).reshape(-1, 2)
    if strategy == "hybrid":
        desired = p + consensus_delta(p, pts, beta) + attraction * (a - p)
    else:
        desired = target_point(p, a, beta)
    desired = desired + separation_delta(desired, np.array(intents).reshape(-1, 2),
                                         min_separation, tie_angle=tie_angle)
    want = bound_step(p, desired, max_step=max_step, arena=ARENA)
    got = plan_xy(x, y, strategy=strategy, attractor=(tx, ty), beta=beta,
                  attraction=attraction, neighbours=heard, intents=intents,
                  min_separation=min_separation, max_step=max_step,
                  arena=(float(ARENA[0]), float(ARENA[1])), tie_angle=tie_angle)
    assert got == pytest.approx(tuple(want), abs=1e-12, rel=0)


@pytest.mark.parametrize("strategy", ["hybrid", "cptp"])
def test_plan_rows_is_plan_xy_row_by_row(strategy):
    """The robots host's motion of M robots at once against each robot's own plan_xy:
    live and stale neighbours, intents close enough to push (one exactly on the point the
    rule goes for: the tie), long steps cut to reach, points outside the arena."""
    rng = np.random.default_rng(11)
    m, k, arena, sep = 200, 6, (10.0, 8.0), 0.6
    x, y = rng.uniform(0, 10, m), rng.uniform(0, 8, m)
    ax, ay = rng.uniform(-2, 12, m), rng.uniform(-2, 10, m)
    hx, hy = x[:, None] + rng.normal(0, 1, (m, k)), y[:, None] + rng.normal(0, 1, (m, k))
    heard = rng.random((m, k)) < 0.7
    beta = np.where(rng.random(m) < 0.2, 1.0, 0.4)  # some rows go home (beta 1)
    hybrid = np.full(m, strategy == "hybrid") & (beta < 1.0)
    cx = np.where(hybrid, x + 0.4 * (np.where(heard, hx, 0).sum(1) / np.maximum(heard.sum(1), 1)
                                     - x) + 0.2 * (ax - x), 0.6 * x + 0.4 * ax)
    ix = cx[:, None] + rng.normal(0, 0.4, (m, k))
    iy = rng.normal(0, 0.4, (m, k))
    iy += np.where(hybrid, y + 0.4 * (np.where(heard, hy, 0).sum(1)
                                      / np.maximum(heard.sum(1), 1) - y) + 0.2 * (ay - y),
                   0.6 * y + 0.4 * ay)[:, None]
    live = rng.random((m, k)) < 0.8
    max_step = np.where(rng.random(m) < 0.5, 0.5, 1.0)
    tie = rng.uniform(0, 2 * np.pi, m)
    nx, ny = plan_rows(x, y, attractor=(ax, ay), hybrid=hybrid, beta=beta, attraction=0.2,
                       neighbours=(hx, hy, heard), intents=(ix, iy, live),
                       min_separation=sep, max_step=max_step, arena=arena, tie_angle=tie)
    pushed = 0
    for i in range(m):
        rule = "hybrid" if hybrid[i] else "pure-cptp"
        neighbours = [(a, b) for a, b, h in zip(hx[i], hy[i], heard[i], strict=True) if h]
        intents = [(a, b) for a, b, h in zip(ix[i], iy[i], live[i], strict=True) if h]
        want = plan_xy(float(x[i]), float(y[i]), strategy=rule,
                       attractor=(float(ax[i]), float(ay[i])), beta=float(beta[i]),
                       attraction=0.2, neighbours=neighbours if hybrid[i] else [],
                       intents=intents, min_separation=sep, max_step=float(max_step[i]),
                       arena=arena, tie_angle=float(tie[i]))
        alone = plan_xy(float(x[i]), float(y[i]), strategy=rule,
                        attractor=(float(ax[i]), float(ay[i])), beta=float(beta[i]),
                        attraction=0.2, neighbours=neighbours if hybrid[i] else [],
                        intents=[], min_separation=sep, max_step=float(max_step[i]),
                        arena=arena, tie_angle=float(tie[i]))
        pushed += want != alone
        assert (nx[i], ny[i]) == pytest.approx(want, abs=1e-12), i
    assert pushed > 20  # the separation push was exercised


def test_plan_rows_parts_coincident_robots_along_their_tie_angles():
    x, y = np.array([2.0, 5.0]), np.array([2.0, 5.0])
    point = (np.array([3.0, 5.0]), np.array([2.0, 6.0]))  # where the rule goes (beta 1)
    intents = (point[0][:, None], point[1][:, None], np.ones((2, 1), dtype=bool))
    tie = np.array([0.5, 2.0])
    nx, ny = plan_rows(x, y, attractor=point, hybrid=np.zeros(2, bool), beta=np.ones(2),
                       attraction=0.0, neighbours=None, intents=intents, min_separation=0.3,
                       max_step=np.full(2, 5.0), arena=(10.0, 10.0), tie_angle=tie)
    for i in range(2):
        want = plan_xy(float(x[i]), float(y[i]), strategy="cptp",
                       attractor=(float(point[0][i]), float(point[1][i])), beta=1.0,
                       attraction=0.0, neighbours=[],
                       intents=[(float(point[0][i]), float(point[1][i]))], min_separation=0.3,
                       max_step=5.0, arena=(10.0, 10.0), tie_angle=float(tie[i]))
        assert (nx[i], ny[i]) == pytest.approx(want, abs=1e-12)
