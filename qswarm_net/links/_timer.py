"""Timers that fire on time on average: learn the event loop's lateness and aim earlier.

An event loop wakes late: epoll rounds every wait up to a millisecond, and even a
microsecond `select()` loop on a busy 2-core host wakes some 50-200 us after the deadline.
Left alone, every shaped delay would be that much longer than the model says. A
`TimerSlack` tracks the median lateness of the timers it scheduled (a sign-step
stochastic approximation) and schedules each timer that much early, so that applied
delays match the modelled ones in the median; individual timers still scatter by the
loop's jitter. One instance per event loop is best (a `SwarmSession` shares one across its
nodes); each shaper makes its own when given none.
"""

from __future__ import annotations

__all__ = ["TimerSlack"]

STEP_S = 5e-6
"""How far one observation moves the estimate, seconds."""
MAX_SLACK_S = 2e-3
"""The estimate never exceeds this (a stalled loop must not make timers fire very early)."""
ON_TIME_S = 1e-6
"""Lateness within this is on time: a virtual clock lands on a due time up to float
rounding (1e-17 s), which must not count as late and drift the estimate."""


class TimerSlack:
    """Median lateness of this loop's timers, in real seconds."""

    __slots__ = ("estimate",)

    def __init__(self) -> None:
        self.estimate = 0.0

    def aim(self, when: float) -> float:
        """The loop time to schedule a timer due at `when` (real seconds)."""
        return when - self.estimate

    def observe(self, lateness: float) -> None:
        """Feed how late (>0) or early (<0) a timer due at its deadline actually ran."""
        if lateness > ON_TIME_S:
            self.estimate = min(self.estimate + STEP_S, MAX_SLACK_S)
        elif lateness < -ON_TIME_S:
            self.estimate = max(self.estimate - STEP_S, 0.0)
