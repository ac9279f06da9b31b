"""Asyncio event loops on a virtual clock: they jump to the next timer instead of waiting.

`VirtualClockLoop`: shapers run on it in modelled time at full CPU speed (tests, offline
studies). Only timers are virtual: real I/O still works, but nothing waits for it to take
time. `HorizonClockLoop`: the same jumps, but never past a horizon that follows the real
clock some fixed time behind; a shared channel's service runs on it (`ChannelModel`), so
that every timer runs exactly on its due time, in order, and work that arrives from the
network in time is scheduled before the clock gets there. `model_clock_loop()` is a horizon
loop without lag: the loop of a swarm in one process, whose host work takes no modelled
time (docs/links.md, "Modelled time and wall time"). A horizon loop's `permit` holds its
clock for the lockstep clock of a swarm over processes ("One clock across processes").

The clock of either moves only while the loop is idle, and never while frames that this
process put for its own subscribers are still on their way through Zenoh's threads
(`expect` / `arrived`, which a `SwarmSession` calls): a delivery is handled at the modelled
instant it was put, however long the host takes to hand it over. One that takes longer than
`IN_FLIGHT_WAIT_S` is given up on (counted in `overdue`) and handled when it comes.
"""

from __future__ import annotations

import asyncio
import math
import selectors
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["IN_FLIGHT_WAIT_S", "HorizonClockLoop", "VirtualClockLoop", "model_clock_loop"]

PERMIT_POLL_S = 0.05
"""Real seconds a loop held at its permit waits for I/O before it looks again."""
IN_FLIGHT_WAIT_S = 1.0
"""Real seconds the clock waits, at most, for frames in flight to this process's own
subscribers before it moves on without them (a host that stalls Zenoh's threads)."""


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
            if self._loop.unsettled():
                return self._settle()
            self._loop.advance(timeout)
            timeout = 0
        return self._inner.select(timeout)

    def _settle(self) -> list[tuple[selectors.SelectorKey, int]]:
        """Wait (real time) for the frames in flight to reach the loop, without moving the
        clock: the loop then handles them at this instant. Past IN_FLIGHT_WAIT_S of
        waiting for the same frames, give up on them (`overdue`)."""
        loop = self._loop
        if loop._ready:  # type: ignore[attr-defined]  # a hand-over came: run it first
            return self._inner.select(0)
        now = time.monotonic()
        if loop._settle_since is None:
            loop._settle_since = now
        left = loop._settle_since + IN_FLIGHT_WAIT_S - now
        if left <= 0:
            loop.give_up()
            return self._inner.select(0)
        return self._inner.select(min(left, 0.05))

    def get_map(self) -> Any:
        return self._inner.get_map()

    def close(self) -> None:
        self._inner.close()


class _HorizonSelector(_JumpSelector):
    """Jumps to the next timer when the horizon has passed it; else waits for the horizon
    to get there (or for I/O) in real time, and moves the clock as far as it may. Before
    it waits it tells the loop's `idle_hook` when its next timer is due (a lockstep
    clock's participants report it)."""

    _loop: HorizonClockLoop

    def __init__(self, loop: HorizonClockLoop) -> None:
        super().__init__(loop)
        self._inner.close()
        self._inner = selectors.SelectSelector()  # microsecond waits; the loop has few fds

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        loop = self._loop
        if timeout is not None and timeout <= 0:
            return self._inner.select(0)
        if loop.unsettled():
            return self._settle()
        now = loop.time()
        target = math.inf if timeout is None else now + timeout
        if loop.idle_hook is not None:
            loop.idle_hook(target)
        wall = loop.wall_horizon()
        if target <= min(wall, loop.permit):
            loop.behind(wall - target)
            loop.advance(timeout)  # type: ignore[arg-type]  # finite: target is
            return self._inner.select(0)
        limit = min(target, loop.permit)
        if limit == math.inf:                    # no timers, no permit: wait for I/O
            events = self._inner.select(None)
        elif limit <= wall:
            if now < limit:                      # up to a new permit at once
                loop.advance(limit - now)
                return self._inner.select(0)
            events = self._inner.select(PERMIT_POLL_S)  # held at the permit: wait for a new one
        else:
            events = self._inner.select(limit - wall)
        loop.advance(max(min(limit, loop.horizon()) - now, 0.0))
        return events


class VirtualClockLoop(asyncio.SelectorEventLoop):
    """A selector event loop whose `time()` starts at 0 and jumps to each due timer.

    Use as `asyncio.Runner(loop_factory=VirtualClockLoop)`.
    """

    _selector_class: type[_JumpSelector] = _JumpSelector

    def __init__(self, start: float = 0.0) -> None:
        self._virtual_now = start
        self._in_flight = 0
        self._flight_lock = threading.Lock()
        self._settle_since: float | None = None
        self.overdue = 0
        """Frames in flight that the clock stopped waiting for (IN_FLIGHT_WAIT_S)."""
        super().__init__(self._selector_class(self))

    def time(self) -> float:
        """The virtual clock, in seconds."""
        return self._virtual_now

    def advance(self, seconds: float) -> None:
        """Move the clock forward by `seconds` (>= 0)."""
        self._virtual_now += seconds

    def expect(self, n: int) -> None:
        """`n` frames were put that this process's own subscribers will get (any thread):
        the clock waits for them."""
        with self._flight_lock:
            self._in_flight += n

    def arrived(self, n: int) -> None:
        """`n` expected frames were handed to the loop (any thread; after the hand-over)."""
        with self._flight_lock:
            self._in_flight = max(self._in_flight - n, 0)

    @property
    def in_flight(self) -> int:
        """Expected frames not yet handed to the loop."""
        return self._in_flight

    def unsettled(self) -> bool:
        """Whether the clock must not move yet: frames are in flight, or a hand-over is
        waiting to run (on the loop thread, called by the selector)."""
        if self._ready or self._in_flight > 0:  # type: ignore[attr-defined]
            return True
        self._settle_since = None
        return False

    def give_up(self) -> None:
        """Stop waiting for the frames in flight (they are handled when they come)."""
        with self._flight_lock:
            self.overdue += self._in_flight
            self._in_flight = 0
        self._settle_since = None

    def behind(self, seconds: float) -> None:
        """The clock was `seconds` behind its horizon when it jumped (a horizon loop)."""


class HorizonClockLoop(VirtualClockLoop):
    """A virtual-clock loop whose clock never passes `real elapsed - lag_s`, nor `permit`.

    Its time is the real seconds since `origin` (a `time.monotonic()` value) as far as
    timers have been run: it jumps straight to each due timer once the horizon
    (`time.monotonic() - origin - lag_s`) has passed it, and otherwise waits in real time.
    Callbacks due at one instant all run, and what they schedule at that instant too,
    before the clock moves on: order follows due times exactly, however late the host
    runs the loop. Something scheduled from outside for a time ahead of the clock (at
    most `lag_s` late in real time) runs on its time.

    `permit` (loop time, default no bound) holds the clock for a lockstep clock across
    processes (`qswarm_net.transport.ChannelClient`); `idle_hook(next_due)` is called
    whenever the loop is about to wait, with its next timer's due time (inf for none).
    """

    _selector_class = _HorizonSelector

    def __init__(self, origin: float, lag_s: float, *,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.origin = origin
        self.lag_s = lag_s
        self._monotonic = monotonic
        self.permit = math.inf
        self.idle_hook: Callable[[float], None] | None = None
        self.behind_max_s = 0.0
        """The most the clock trailed its horizon when it had to jump (real s): how far the
        host fell behind the pace the time scale asks for."""
        super().__init__(start=self.wall_horizon())

    def wall_horizon(self) -> float:
        """How far the real clock lets the clock go now: real seconds since `origin`, less
        the lag."""
        return self._monotonic() - self.origin - self.lag_s

    def horizon(self) -> float:
        """How far the clock may go now: the real clock's horizon, held at `permit`."""
        return min(self.wall_horizon(), self.permit)

    def next_due(self) -> float:
        """When the earliest timer is due (inf for none; a cancelled one counts)."""
        scheduled = self._scheduled  # type: ignore[attr-defined]
        return scheduled[0].when() if scheduled else math.inf

    def behind(self, seconds: float) -> None:
        if seconds > self.behind_max_s:
            self.behind_max_s = seconds


def model_clock_loop() -> HorizonClockLoop:
    """The loop of a swarm in one process: a `HorizonClockLoop` without lag, from now.

    Its clock follows the real clock while the loop is idle, and stands still while the
    host works or Zenoh hands over this process's own frames, so that host time is not
    modelled time; a host too slow for the time scale makes the run slower, not different
    (`behind_max_s` says by how much)."""
    return HorizonClockLoop(time.monotonic(), 0.0)
