"""The target: its quantum state psi_T, and the estimate of where it is (the cloud centre)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from protocol import Encoding
from qswarm_net.errors import ConfigError
from qswarm_net.quantum import get_encoding, state_from_position

__all__ = ["estimate_target", "target_state"]


def target_state(
    encoding: str, target: tuple[float, float], arena: tuple[float, float]
) -> NDArray[np.complex128]:
    """psi_T of a target at `target` (x, y), m, in an arena (w, h), m: shape (d,).

    The position is scaled into the unit square and the target is "found" (s = 1):
    plane+s -> state_from_position(x/w, y/h, s=1); plane -> state_from_position(x/w, y/h);
    line -> state_from_position(x/w, s=1). Raises ConfigError for an unknown encoding or a
    target outside the arena.
    """
    enc = get_encoding(encoding)
    (x, y), (w, h) = target, arena
    if not (0.0 <= x <= w and 0.0 <= y <= h):
        raise ConfigError("target", f"{target!r} is outside the arena 0..{w} x 0..{h} m")
    u, v = x / w, y / h
    if enc is Encoding.PLANE_S:
        return state_from_position(u, v, 1.0)
    if enc is Encoding.PLANE:
        return state_from_position(u, v)
    return state_from_position(u, s=1.0)


def estimate_target(
    prior: tuple[float, float],
    positions: ArrayLike,
    proximity: ArrayLike,
    *,
    sighting: float,
    prior_weight: float,
) -> tuple[float, float]:
    """The target estimate, m: the prior refined by the robots that sense the target.

    A robot whose proximity s_i >= `sighting` counts as a sighting at its position p_i
    (M, 2), m, with weight s_i; the estimate is
    (prior_weight * prior + sum s_i p_i) / (prior_weight + sum s_i). With no sighting it
    is the prior; prior_weight says how many sure sightings the prior is worth.
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(proximity, dtype=np.float64).reshape(-1)
    w = np.where(s >= sighting, s, 0.0)
    total = prior_weight + float(w.sum())
    if total <= 0.0:
        return float(prior[0]), float(prior[1])
    cx = (prior_weight * prior[0] + float(w @ p[:, 0])) / total
    cy = (prior_weight * prior[1] + float(w @ p[:, 1])) / total
    return cx, cy
