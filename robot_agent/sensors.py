"""Simulated on-board devices: the target-proximity sensor, the battery, sensor faults."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

SENSOR_FAULT_CODE = 101
"""`ErrorAlert.error_code` and `StatusUpdate.error_code` of a proximity-sensor fault."""
MAX_TIME_LEFT_S = 1e9
"""Cap of `Battery.time_left_s` when nothing drains the battery, s."""


def proximity(distance: ArrayLike, sensing_range: float) -> float | NDArray[np.float64]:
    """The noiseless proximity exp(-d^2 / (2 r^2)) at distance d m from the target, in (0, 1].

    Works on a scalar or an array of distances (a float, as a robot's reading has, without
    numpy's cost per call).
    """
    if type(distance) is float:
        return math.exp(-(distance * distance) / (2.0 * sensing_range * sensing_range))
    d = np.asarray(distance, dtype=np.float64)
    value = np.exp(-(d * d) / (2.0 * sensing_range * sensing_range))
    return float(value) if value.ndim == 0 else value


class ProximitySensor:
    """A noisy target-proximity sensor: exp(-d^2 / (2 range^2)) + N(0, sigma^2), clipped to [0, 1].

    `rng` is the robot's own seeded generator, so a robot's readings repeat from its seed.
    """

    def __init__(self, *, sensing_range: float, sigma: float, rng: np.random.Generator) -> None:
        self.sensing_range = float(sensing_range)
        self.sigma = float(sigma)
        self._rng = rng

    def read(self, position: ArrayLike, target: ArrayLike) -> float:
        """One reading at `position` of a target at `target` (both (x, y) in m), in [0, 1]."""
        p = np.asarray(position, dtype=np.float64)
        t = np.asarray(target, dtype=np.float64)
        distance = math.hypot(float(p[0]) - float(t[0]), float(p[1]) - float(t[1]))
        clean = proximity(distance, self.sensing_range)
        noise = self._rng.normal(0.0, self.sigma) if self.sigma > 0.0 else 0.0
        return min(1.0, max(0.0, clean + noise))


class SensorFaults:
    """Seeded faults: `roll()` is True with probability `probability` (one draw per round)."""

    def __init__(self, probability: float, rng: np.random.Generator) -> None:
        self.probability = float(probability)
        self._rng = rng

    def roll(self) -> bool:
        """Whether the sensor faults this round."""
        if self.probability <= 0.0:
            return False
        return bool(self._rng.random() < self.probability)


@dataclass(frozen=True, slots=True)
class BatteryCrossing:
    """What one `Battery.drain` crossed: `low` and/or `critical` (each downward, once)."""

    low: bool = False
    critical: bool = False


class Battery:
    """A battery that drains per metre driven and per modelled second.

    `level` is the state of charge, a fraction in [0, 1]. `drain` reports a crossing of the
    low or critical threshold once, when the level falls below it; `charge` above a
    threshold re-arms it.
    """

    def __init__(self, *, initial: float, drain_per_m: float, drain_per_s: float,
                 low: float, critical: float) -> None:
        self.level = float(initial)
        self.drain_per_m = float(drain_per_m)
        self.drain_per_s = float(drain_per_s)
        self.low = float(low)
        self.critical = float(critical)
        self._below_low = self.level < self.low
        self._below_critical = self.level < self.critical

    @property
    def is_low(self) -> bool:
        """The level is below the low threshold."""
        return self._below_low

    @property
    def is_critical(self) -> bool:
        """The level is below the critical threshold."""
        return self._below_critical

    @property
    def empty(self) -> bool:
        """Nothing is left: the robot cannot move."""
        return self.level <= 0.0

    def drain(self, *, metres: float = 0.0, seconds: float = 0.0) -> BatteryCrossing:
        """Use the charge for `metres` m driven and `seconds` modelled s; report crossings."""
        used = self.drain_per_m * max(metres, 0.0) + self.drain_per_s * max(seconds, 0.0)
        self.level = max(0.0, self.level - used)
        low = not self._below_low and self.level < self.low
        critical = not self._below_critical and self.level < self.critical
        self._below_low = self._below_low or low
        self._below_critical = self._below_critical or critical
        return BatteryCrossing(low, critical)

    def charge(self, fraction: float) -> None:
        """Add `fraction` of charge (capped at 1); a level back above a threshold re-arms it."""
        self.level = min(1.0, self.level + max(fraction, 0.0))
        self._below_low = self.level < self.low
        self._below_critical = self.level < self.critical

    def time_left_s(self, speed_m_s: float) -> float:
        """Estimated modelled seconds until empty when driving at `speed_m_s`, capped at
        MAX_TIME_LEFT_S."""
        rate = self.drain_per_s + self.drain_per_m * max(speed_m_s, 0.0)
        if rate <= 0.0:
            return MAX_TIME_LEFT_S
        return min(self.level / rate, MAX_TIME_LEFT_S)
