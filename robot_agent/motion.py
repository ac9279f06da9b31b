"""Classical motion of one robot: strategies, separation, arena and speed bounds.

Positions are (2,) float arrays in metres, in the arena frame [0, width] x [0, height].
Each function works on one robot and the (k, 2) array of what it heard, with numpy; the
agent calls them once per round.
"""

from __future__ import annotations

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
    if strategy == Strategy.HYBRID:
        desired = p + consensus_delta(p, neighbours, beta) + attraction * (a - p)
    elif strategy in (Strategy.CPTP, Strategy.PURE_CPTP):
        desired = target_point(p, a, beta)
    else:
        raise ConfigError("strategy", f"{strategy!r} is not one of {', '.join(Strategy.names())}")
    desired = desired + separation_delta(desired, intents, min_separation, tie_angle=tie_angle)
    return bound_step(p, desired, max_step=max_step, arena=arena)
