"""Asyncio event loops on a virtual clock: they jump to the next timer instead of waiting.

`VirtualClockLoop`: shapers run on it in modelled time at full CPU speed (tests, offline
studies). Only timers are virtual: real I/O still works, but nothing waits for it to take
time. `HorizonClockLoop`: the same jumps, but never past a horizon that follows the real
clock some fixed time behind; a shared channel's service runs on it (`ChannelModel`), so
that every timer runs exactly on its due time, in order, and work that arrives from the
network in time is scheduled before the clock gets there.
"""

from __future__ import annotations

import asyncio
import selectors
import time
from collections.abc import Callable
from typing import Any

__all__ = ["HorizonClockLoop", "VirtualClockLoop"]


class _JumpSelector(selectors.BaseSelector):
    """A selector that, asked to wait, advances the loop's clock by the wait instead."""

    def __init__(self, loop: VirtualClockLoop) -> None:
        self._loop = loop
        self._inner = selectors.DefaultSelector()

    def register(self, fileobj: Any, events: int, data: Any = None) -> selectors.SelectorKey:
        return self._inner.register(fileobj, events, data)

    def unregister(self, fileobj: Any) -> selectors.SelectorKey:
        return self._inner.unregister(fileobj)

    def modify(self, fileobj: Any, events: int, data: Any = None) -> selectors.SelectorKey:
        return self._inner.modify(fileobj, events, data)

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        if timeout is not None and timeout > 0:
            self._loop.advance(timeout)
            timeout = 0
        return self._inner.select(timeout)

    def get_map(self) -> Any:
        return self._inner.get_map()

    def close(self) -> None:
        self._inner.close()


class _HorizonSelector(_JumpSelector):
    """Jumps to the next timer when the horizon has passed it; else waits for the horizon
    to get there (or for I/O) in real time, and moves the clock as far as it may."""

    _loop: HorizonClockLoop

    def __init__(self, loop: HorizonClockLoop) -> None:
        super().__init__(loop)
        self._inner.close()
        self._inner = selectors.SelectSelector()  # microsecond waits; the loop has few fds

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        loop = self._loop
        if timeout is not None and timeout <= 0:
            return self._inner.select(0)
        now = loop.time()
        if timeout is None:                      # no timers: wait for I/O
            events = self._inner.select(None)
            loop.advance(max(loop.horizon() - now, 0.0))
            return events
        target = now + timeout
        ahead = target - loop.horizon()
        if ahead <= 0:
            loop.advance(timeout)
            return self._inner.select(0)
        events = self._inner.select(ahead)
        loop.advance(max(min(target, loop.horizon()) - now, 0.0))
        return events



class VirtualClockLoop(asyncio.SelectorEventLoop):
    """A selector event loop whose `time()` starts at 0 and jumps to each due timer.

    Use as `asyncio.Runner(loop_factory=VirtualClockLoop)`.
    """

    _selector_class: type[_JumpSelector] = _JumpSelector

    def __init__(self, start: float = 0.0) -> None:
        self._virtual_now = start
        super().__init__(self._selector_class(self))

    def time(self) -> float:
        """The virtual clock, in seconds."""
        return self._virtual_now

    def advance(self, seconds: float) -> None:
        """Move the clock forward by `seconds` (>= 0)."""
        self._virtual_now += seconds


class HorizonClockLoop(VirtualClockLoop):
    """A virtual-clock loop whose clock never passes `real elapsed - lag_s`.

    Its time is the real seconds since `origin` (a `time.monotonic()` value) as far as
    timers have been run: it jumps straight to each due timer once the horizon
    (`time.monotonic() - origin - lag_s`) has passed it, and otherwise waits in real time.
    Callbacks due at one instant all run, and what they schedule at that instant too,
    before the clock moves on: order follows due times exactly, however late the host
    runs the loop. Something scheduled from outside for a time ahead of the clock (at
    most `lag_s` late in real time) runs on its time.
    """

    _selector_class = _HorizonSelector

    def __init__(self, origin: float, lag_s: float, *,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.origin = origin
        self.lag_s = lag_s
        self._monotonic = monotonic
        super().__init__(start=self.horizon())

    def horizon(self) -> float:
        """How far the clock may go now: real seconds since `origin`, less the lag."""
        return self._monotonic() - self.origin - self.lag_s
