"""Classical motion of one robot: strategies, separation, arena and speed bounds.

Positions are (2,) float arrays in metres, in the arena frame [0, width] x [0, height].
Each function works on one robot and the (k, 2) array of what it heard, with numpy.
`plan_xy` is the one round's rule that the agent calls, on plain floats: a robot hears a
handful of neighbours, and numpy's fixed cost per call on (2,) and (6, 2) arrays was
about 40 us of a robot's round (of some 300); it follows the numpy functions' arithmetic
step for step (tests/unit/test_agent_motion.py checks them against each other).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from protocol import Strategy
from qswarm_net.errors import ConfigError

Vector = NDArray[np.float64]


def consensus_delta(position: ArrayLike, neighbours: ArrayLike, beta: float) -> Vector:
    """The consensus move beta * sum_j w_ij (x_j - x_i) with uniform w_ij = 1/k, m.

    neighbours: (k, 2) positions heard; k = 0 gives a zero move.
    """
    p = np.asarray(position, dtype=np.float64)
    others = np.asarray(neighbours, dtype=np.float64).reshape(-1, 2)
    if others.shape[0] == 0:
        return np.zeros(2)
    return beta * (others.mean(axis=0) - p)


def target_point(position: ArrayLike, target: ArrayLike, beta: float) -> Vector:
    """The CPTP motion x <- (1 - beta) x + beta x_T, m."""
    p = np.asarray(position, dtype=np.float64)
    return (1.0 - beta) * p + beta * np.asarray(target, dtype=np.float64)


def separation_delta(
    position: ArrayLike, others: ArrayLike, min_separation: float, *, tie_angle: float = 0.0
) -> Vector:
    """The push away from every point of `others` closer than `min_separation`, m.

    Each close point pushes by (min_separation - distance) along the line from it to the
    robot, so one push alone restores the separation; the pushes add up. A point exactly on
    the robot pushes by min_separation along `tie_angle` (rad), which callers pick per robot
    so that two coincident robots part in different directions.
    """
    p = np.asarray(position, dtype=np.float64)
    pts = np.asarray(others, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0 or min_separation <= 0.0:
        return np.zeros(2)
    diff = p - pts
    dist = np.hypot(diff[:, 0], diff[:, 1])
    close = dist < min_separation
    if not close.any():
        return np.zeros(2)
    diff, dist = diff[close], dist[close]
    tie = dist == 0.0
    unit = np.empty_like(diff)
    unit[~tie] = diff[~tie] / dist[~tie, None]
    unit[tie] = (np.cos(tie_angle), np.sin(tie_angle))
    return ((min_separation - dist)[:, None] * unit).sum(axis=0)


def bound_step(position: ArrayLike, desired: ArrayLike, *, max_step: float,
               arena: ArrayLike) -> Vector:
    """`desired`, moved back so that the step from `position` is at most `max_step` m and
    the result lies in the arena [0, width] x [0, height].

    Clipping into the arena after shortening cannot lengthen the step (the arena is convex
    and the start lies inside it).
    """
    p = np.asarray(position, dtype=np.float64)
    delta = np.asarray(desired, dtype=np.float64) - p
    length = float(np.hypot(delta[0], delta[1]))
    if length > max_step:
        delta = delta * (max_step / length)
    return np.clip(p + delta, 0.0, np.asarray(arena, dtype=np.float64))


def plan_step(
    position: ArrayLike,
    *,
    strategy: str,
    attractor: ArrayLike,
    beta: float,
    attraction: float,
    neighbours: ArrayLike,
    intents: ArrayLike,
    min_separation: float,
    max_step: float,
    arena: ArrayLike,
    tie_angle: float = 0.0,
) -> Vector:
    """One round's new position, m.

    hybrid: x + beta * mean_j (x_j - x) + attraction * (attractor - x), over the
    `neighbours` (k, 2) heard; cptp and pure-cptp: (1 - beta) x + beta * attractor. Then the
    separation push of that point away from the waypoints `intents` (m, 2) that neighbours
    announced, then the speed and arena bounds (`bound_step`).
    Raises ConfigError for an unknown strategy.
    """
    p = np.asarray(position, dtype=np.float64)
    a = np.asarray(attractor, dtype=np.float64)
    w = np.asarray(arena, dtype=np.float64)
    x, y = plan_xy(
        float(p[0]), float(p[1]), strategy=strategy, attractor=(float(a[0]), float(a[1])),
        beta=beta, attraction=attraction,
        neighbours=np.asarray(neighbours, dtype=np.float64).reshape(-1, 2).tolist(),
        intents=np.asarray(intents, dtype=np.float64).reshape(-1, 2).tolist(),
        min_separation=min_separation, max_step=max_step, arena=(float(w[0]), float(w[1])),
        tie_angle=tie_angle,
    )
    return np.array([x, y])


def plan_xy(
    x: float,
    y: float,
    *,
    strategy: str,
    attractor: tuple[float, float],
    beta: float,
    attraction: float,
    neighbours: Sequence[Sequence[float]],
    intents: Sequence[Sequence[float]],
    min_separation: float,
    max_step: float,
    arena: tuple[float, float],
    tie_angle: float = 0.0,
) -> tuple[float, float]:
    """`plan_step` on plain floats: from (x, y), the new (x, y), m.

    neighbours and intents: (x, y) pairs, m. The same rule and the same operations in the
    same order as `consensus_delta`, `target_point`, `separation_delta` and `bound_step`
    (sums in the order of the points): `settle_xy` of `rule_xy`. Raises ConfigError for an
    unknown strategy.
    """
    dx, dy = rule_xy(x, y, strategy=strategy, attractor=attractor, beta=beta,
                     attraction=attraction, neighbours=neighbours)
    return settle_xy(x, y, dx, dy, intents=intents, min_separation=min_separation,
                     max_step=max_step, arena=arena, tie_angle=tie_angle)


def rule_xy(
    x: float,
    y: float,
    *,
    strategy: str,
    attractor: tuple[float, float],
    beta: float,
    attraction: float,
    neighbours: Sequence[Sequence[float]],
) -> tuple[float, float]:
    """The point the strategy's rule goes for from (x, y), before separation and bounds, m:
    hybrid x + beta * mean_j (x_j - x) + attraction * (attractor - x); cptp and pure-cptp
    (1 - beta) x + beta * attractor. Raises ConfigError for an unknown strategy."""
    ax, ay = attractor
    if strategy == Strategy.HYBRID:
        k = len(neighbours)
        cx = cy = 0.0
        if k:
            sx, sy = neighbours[0][0], neighbours[0][1]
            for nx, ny in neighbours[1:]:
                sx += nx
                sy += ny
            cx, cy = beta * (sx / k - x), beta * (sy / k - y)
        dx = x + cx + attraction * (ax - x)
        dy = y + cy + attraction * (ay - y)
    elif strategy in (Strategy.CPTP, Strategy.PURE_CPTP):
        dx, dy = (1.0 - beta) * x + beta * ax, (1.0 - beta) * y + beta * ay
    else:
        raise ConfigError("strategy", f"{strategy!r} is not one of {', '.join(Strategy.names())}")
    return dx, dy


def settle_xy(
    x: float,
    y: float,
    dx: float,
    dy: float,
    *,
    intents: Sequence[Sequence[float]],
    min_separation: float,
    max_step: float,
    arena: tuple[float, float],
    tie_angle: float = 0.0,
) -> tuple[float, float]:
    """Where a robot at (x, y) that goes for (dx, dy) ends up, m: pushed away from the
    waypoints `intents` closer than `min_separation` (`separation_delta`), then kept within
    `max_step` of (x, y) and inside the arena (`bound_step`), on plain floats."""
    if intents and min_separation > 0.0:
        push = None
        for ix, iy in intents:
            ux, uy = dx - ix, dy - iy
            dist = math.hypot(ux, uy)
            if not dist < min_separation:
                continue
            if dist == 0.0:
                ux, uy = math.cos(tie_angle), math.sin(tie_angle)
            else:
                ux, uy = ux / dist, uy / dist
            gap = min_separation - dist
            if push is None:
                push = (gap * ux, gap * uy)
            else:
                push = (push[0] + gap * ux, push[1] + gap * uy)
        if push is not None:
            dx, dy = dx + push[0], dy + push[1]
    step_x, step_y = dx - x, dy - y
    length = math.hypot(step_x, step_y)
    if length > max_step:
        scale = max_step / length
        step_x, step_y = step_x * scale, step_y * scale
    width, height = arena
    return min(max(x + step_x, 0.0), width), min(max(y + step_y, 0.0), height)


Sightings = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]
"""Points heard by M robots, k columns each: x (M, k), y (M, k) in m, and which are live."""


def plan_rows(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    *,
    attractor: tuple[NDArray[np.float64], NDArray[np.float64]],
    hybrid: NDArray[np.bool_],
    beta: NDArray[np.float64],
    attraction: float,
    neighbours: Sightings | None,
    intents: Sightings | None,
    min_separation: float,
    max_step: NDArray[np.float64],
    arena: tuple[float, float],
    tie_angle: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """`plan_xy` of M robots at once (the robots host's step), on (M,) arrays: row i is
    `plan_xy(x[i], y[i], ...)` with row i's live neighbours and intents in column order,
    the hybrid rule where `hybrid[i]`, else the CPTP rule with `beta[i]`. The same
    operations in the same order (sums column by column, left to right); the unit tests
    hold the two against each other."""
    ax, ay = attractor
    dx, dy = (1.0 - beta) * x + beta * ax, (1.0 - beta) * y + beta * ay
    if hybrid.any():
        cx = cy = 0.0
        if neighbours is not None and neighbours[2].shape[1]:
            hx, hy, live = neighbours
            k = live.sum(axis=1)
            sx = _column_sum(np.where(live, hx, 0.0))
            sy = _column_sum(np.where(live, hy, 0.0))
            safe = np.maximum(k, 1)
            cx = np.where(k > 0, beta * (sx / safe - x), 0.0)
            cy = np.where(k > 0, beta * (sy / safe - y), 0.0)
        hdx = x + cx + attraction * (ax - x)
        hdy = y + cy + attraction * (ay - y)
        dx, dy = np.where(hybrid, hdx, dx), np.where(hybrid, hdy, dy)
    if intents is not None and intents[2].shape[1] and min_separation > 0.0:
        ix, iy, live = intents
        ux, uy = dx[:, None] - ix, dy[:, None] - iy
        dist = np.hypot(ux, uy)
        close = live & (dist < min_separation)
        if close.any():
            tie = dist == 0.0
            safe = np.where(tie, 1.0, dist)
            ux = np.where(tie, np.cos(tie_angle)[:, None], ux / safe)
            uy = np.where(tie, np.sin(tie_angle)[:, None], uy / safe)
            gap = min_separation - dist
            pushed = close.any(axis=1)
            dx = np.where(pushed, dx + _column_sum(np.where(close, gap * ux, 0.0)), dx)
            dy = np.where(pushed, dy + _column_sum(np.where(close, gap * uy, 0.0)), dy)
    step_x, step_y = dx - x, dy - y
    length = np.hypot(step_x, step_y)
    long = length > max_step
    scale = np.where(long, max_step / np.where(long, length, 1.0), 1.0)
    step_x = np.where(long, step_x * scale, step_x)
    step_y = np.where(long, step_y * scale, step_y)
    width, height = arena
    return (np.minimum(np.maximum(x + step_x, 0.0), width),
            np.minimum(np.maximum(y + step_y, 0.0), height))


def _column_sum(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row sums of (M, k), column by column from the left (a numpy reduction may pair the
    terms otherwise). A masked column adds 0.0, which changes no sum."""
    out = values[:, 0].copy()
    for c in range(1, values.shape[1]):
        out += values[:, c]
    return out
