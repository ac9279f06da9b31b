"""Which round numbers a robot believes: a window around its coordinator's latest round.

Pure bookkeeping, no network. A round number far from the latest one the robot heard from
the coordinator it follows is not believed at once: a forged update of round 2**32 - 2
would otherwise make every genuine update after it look old. `RoundFollower.judge(r)`
says what to make of round r:

- `ACCEPT`: r is within `window` rounds of the latest round (the latest becomes
  max(latest, r)), or nothing is followed yet (after start, or after a MissionStart: a
  new coordinator is followed from its own MissionStart, from the first round it sends);
- `REJECT`: r is outside the window (counted `round_out_of_window` by the robot);
- `JUMP`: `confirmations` rounds outside the window in a row, each newer than the one
  before and within the window of it, came in: the coordinator really is elsewhere (a
  robot back from a long partition, a coordinator restarted without its MissionStart
  heard). The robot follows r from now on and forgets what it applied before.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["DEFAULT_CONFIRMATIONS", "DEFAULT_ROUND_WINDOW", "RoundFollower", "Verdict"]

DEFAULT_ROUND_WINDOW = 100
"""Rounds a believed round number may lie from the latest one (either way)."""

DEFAULT_CONFIRMATIONS = 3
"""Consecutive, mutually consistent rounds outside the window that move the window."""


class Verdict(Enum):
    ACCEPT = "accept"
    REJECT = "reject"
    JUMP = "jump"


class RoundFollower:
    """The round window of one robot (see the module docstring)."""

    __slots__ = ("_candidate", "_seen", "confirmations", "latest", "window")

    def __init__(self, *, window: int = DEFAULT_ROUND_WINDOW,
                 confirmations: int = DEFAULT_CONFIRMATIONS) -> None:
        if window < 1 or confirmations < 1:
            raise ValueError("window and confirmations must be >= 1")
        self.window = window
        self.confirmations = confirmations
        self.latest: int | None = None
        self._candidate: int | None = None
        self._seen = 0

    def reset(self) -> None:
        """Follow nothing: the next round heard is believed (a new coordinator's start)."""
        self.latest = None
        self._candidate = None
        self._seen = 0

    def judge(self, r: int) -> Verdict:
        """What to make of round r (see the module docstring)."""
        latest = self.latest
        if latest is None or abs(r - latest) <= self.window:
            self.latest = r if latest is None else max(latest, r)
            self._candidate = None
            self._seen = 0
            return Verdict.ACCEPT
        candidate = self._candidate
        if candidate is not None and r == candidate:
            return Verdict.REJECT  # the same round again (its other message): no news
        if candidate is not None and candidate < r <= candidate + self.window:
            self._seen += 1
        else:
            self._seen = 1
        self._candidate = r
        if self._seen < self.confirmations:
            return Verdict.REJECT
        self.latest = r
        self._candidate = None
        self._seen = 0
        return Verdict.JUMP
