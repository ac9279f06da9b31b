"""The modelled clocks of many robots in arrays: `ModelledClock`'s arithmetic, vectorised."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile

__all__ = ["ModelledClocks"]


class ModelledClocks:
    """N robots' `ModelledClock`s (robot_agent._clock), one row each: the same formulas, on
    arrays, so that robots stepped together share one numpy call and a robot stepped alone
    (or not at all) keeps a clock of its own."""

    def __init__(self, link: LinkProfile, n: int, *, step_s: float, paced: bool) -> None:
        self._link = link
        self._step_s = float(step_s)
        self._paced = bool(paced)
        self._scale = link.real_to_modelled(1.0) - link.real_to_modelled(0.0)
        self.skipped = np.zeros(n)
        self.ramp_s = np.zeros(n)
        self.ramp_start = np.zeros(n)
        self.ramp_len = np.ones(n)
        self.last_step = np.full(n, np.nan)

    def now(self, loop_time: float, rows: NDArray[np.intp] | slice = slice(None)
            ) -> NDArray[np.float64]:
        """The clocks of `rows` at `loop_time`, modelled s."""
        value = self._link.real_to_modelled(loop_time) + self.skipped[rows]
        ramp = self.ramp_s[rows]
        done = (loop_time - self.ramp_start[rows]) / self.ramp_len[rows]
        return value + np.where(ramp != 0.0, ramp * np.clip(done, 0.0, 1.0), 0.0)

    def step(self, loop_time: float, rows: NDArray[np.intp]) -> None:
        """A motion step of `rows` begins at `loop_time`."""
        if self._paced:
            return
        self.skipped[rows] += self.ramp_s[rows]
        last = self.last_step[rows]
        gap = np.where(np.isnan(last), 0.0, loop_time - last)
        self.last_step[rows] = loop_time
        ramp = gap > 0.0
        self.ramp_s[rows] = np.where(ramp, self._step_s, 0.0)
        self.ramp_start[rows] = np.where(ramp, loop_time, self.ramp_start[rows])
        self.ramp_len[rows] = np.where(ramp, gap, self.ramp_len[rows])
        self.skipped[rows] += np.where(ramp, 0.0, self._step_s)

    def wall_until(self, target: NDArray[np.float64], loop_time: float) -> NDArray[np.float64]:
        """Loop seconds from `loop_time` until each clock reads `target` (0 if it does)."""
        link = self._link
        value = self.now(loop_time)
        end = self.ramp_start + self.ramp_len
        ramping = (self.ramp_s != 0.0) & (loop_time < end)
        # the link's time is linear in loop time: real_to_modelled takes the array
        at_end = np.where(ramping, link.real_to_modelled(end) + self.skipped + self.ramp_s,
                          value)
        rate = self._scale + np.where(ramping, self.ramp_s / self.ramp_len, 0.0)
        in_ramp = (target - value) / rate
        after = (end - loop_time) + (target - at_end) / self._scale
        plain = (target - value) / self._scale
        out = np.where(ramping, np.where(target <= at_end, in_ramp, after), plain)
        return np.where(target <= value, 0.0, out)
