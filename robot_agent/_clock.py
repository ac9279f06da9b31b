"""A robot's modelled clock: the link's time plus the motion steps (docs/agents.md, "The
modelled clock")."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile

__all__ = ["ModelledClock"]


class ModelledClock:
    """Modelled seconds at a loop time: the link's time (loop time x time scale) plus the
    robot's motion steps of `step_s` that took no wall time.

    Paced, a step takes its wall time and the clock is the link's alone. Unpaced, a step's
    `step_s` is added over the wall time the previous round took (the robot's best guess
    of how long this one lasts), so that what follows the clock (periodic messages) is
    spread over the step; a step that begins before the previous one is fully counted
    counts the rest at once. The first step, with nothing to go by, counts at once. The
    clock never goes back; at each step it calls what `watch` was given, for the timers
    to look again.
    """

    __slots__ = ("_last_step", "_link", "_paced", "_ramp_len", "_ramp_s", "_ramp_start",
                 "_skipped", "_step_s", "_watchers")

    def __init__(self, link: LinkProfile, *, step_s: float, paced: bool) -> None:
        self._link = link
        self._step_s = float(step_s)
        self._paced = bool(paced)
        self._skipped = 0.0  # steps fully counted, modelled s
        self._ramp_s = 0.0  # the step being counted, modelled s
        self._ramp_start = 0.0
        self._ramp_len = 0.0  # loop seconds it is counted over
        self._last_step: float | None = None
        self._watchers: tuple[Callable[[], None], ...] = ()

    @property
    def skipped_s(self) -> float:
        """Modelled seconds of the steps counted or being counted (0 when paced)."""
        return self._skipped + self._ramp_s

    def now(self, loop_time: float) -> float:
        """The clock at `loop_time`, modelled s."""
        value = self._link.real_to_modelled(loop_time) + self._skipped
        if self._ramp_s:
            done = (loop_time - self._ramp_start) / self._ramp_len
            value += self._ramp_s * min(max(done, 0.0), 1.0)
        return value

    def step(self, loop_time: float) -> None:
        """A motion step begins at `loop_time`."""
        if self._paced:
            return
        self._skipped += self._ramp_s
        gap = 0.0 if self._last_step is None else loop_time - self._last_step
        self._last_step = loop_time
        if gap > 0.0:
            self._ramp_s, self._ramp_start, self._ramp_len = self._step_s, loop_time, gap
        else:
            self._skipped += self._step_s
            self._ramp_s = 0.0
        for watcher in self._watchers:
            watcher()

    def watch(self, callback: Callable[[], None]) -> Callable[[], None]:
        """Call `callback()` at each step (the clock changes pace), on the step's thread;
        returns a function that stops it."""
        self._watchers = (*self._watchers, callback)

        def unwatch() -> None:
            self._watchers = tuple(w for w in self._watchers if w is not callback)

        return unwatch

    def wall_until(self, target: float, loop_time: float) -> float:
        """Loop seconds from `loop_time` until the clock reads `target` (0 if it does)."""
        value = self.now(loop_time)
        if target <= value:
            return 0.0
        end = self._ramp_start + self._ramp_len
        if self._ramp_s and loop_time < end:
            at_end = self.now(end)
            if target <= at_end:
                rate = self._link.real_to_modelled(1.0) + self._ramp_s / self._ramp_len
                return (target - value) / rate
            return (end - loop_time) + self._link.modelled_to_real(target - at_end)
        return self._link.modelled_to_real(target - value)
