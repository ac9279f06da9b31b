"""A robot's radio side: the ordered outbox with its sender, and the periodic publishers."""

from __future__ import annotations

import asyncio
import logging
import math
from collections import Counter, deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from protocol import MoveIntent, PositionUpdate, ProtocolError, StatusUpdate
from qswarm_net.errors import TransportError

if TYPE_CHECKING:
    from qswarm_net.transport import Bus

log = logging.getLogger("robot_agent")

FLUSH_TIMEOUT_S = 2.0
"""How long a closing agent waits for its queued messages to leave, wall s."""


class Outbox:
    """A robot's one radio: messages leave one at a time, what matters most first.

    Event messages (state reports, task claims, alerts) leave in the order they were
    queued. Latest-value messages (StatusUpdate, PositionUpdate, MoveIntent) only matter
    in their newest version: at most one of each kind waits, a newer one replaces it
    (counted `superseded`), and they go when no event message is waiting. On a slow link (LoRa at
    1 % duty cycle carries one frame every few seconds) this keeps the round protocol
    moving instead of queueing status behind status forever.

    `put` never blocks (handlers call it); `run()` publishes. Counts `link_dropped` (the
    link model dropped a frame), `bus_closed` (then calls `on_closed`) and `unsendable`.
    """

    PERIODIC: frozenset[type] = frozenset({StatusUpdate, PositionUpdate, MoveIntent})

    def __init__(self, bus: Bus, counters: Counter[str], on_closed: Callable[[], None]) -> None:
        self._bus = bus
        self._counters = counters
        self._on_closed = on_closed
        self._events: deque[Any] = deque()
        self._latest: dict[type, Any] = {}  # periodic kind -> newest unsent message
        self._ready = asyncio.Event()
        self._idle = asyncio.Event()
        self._idle.set()
        self._sending = False

    def put(self, message: Any) -> None:
        """Queue one protocol message."""
        kind = type(message)
        if kind in self.PERIODIC:
            if kind in self._latest:
                self._counters["superseded"] += 1
                del self._latest[kind]  # re-inserted last: the oldest periodic goes first
            self._latest[kind] = message
        else:
            self._events.append(message)
        self._idle.clear()
        self._ready.set()

    def _next(self) -> Any | None:
        if self._events:
            return self._events.popleft()
        if self._latest:
            kind = next(iter(self._latest))
            return self._latest.pop(kind)
        return None

    async def run(self) -> None:
        """Publish queued messages until cancelled."""
        bus, counters = self._bus, self._counters
        while True:
            message = self._next()
            if message is None:
                self._sending = False
                self._idle.set()
                self._ready.clear()
                await self._ready.wait()
                continue
            self._sending = True
            try:
                if not await bus.publish(message):
                    counters["link_dropped"] += 1
            except TransportError:
                counters["bus_closed"] += 1
                self._on_closed()
            except ProtocolError:
                counters["unsendable"] += 1
                log.exception("node %d could not send a %s", bus.node_id, type(message).__name__)

    def pending(self) -> int:
        """Messages waiting to be sent."""
        return len(self._events) + len(self._latest)

    async def flush(self, timeout: float = FLUSH_TIMEOUT_S) -> None:
        """Wait until everything queued has left, at most `timeout` s; counts the rest
        `unsent`."""
        try:
            async with asyncio.timeout(timeout):
                await self._idle.wait()
        except TimeoutError:
            self._counters["unsent"] += self.pending() + int(self._sending)


async def run_periodic(
    jobs: Sequence[tuple[float, Callable[[float], None]]],
    *,
    phase: float,
    stop: Callable[[], bool],
    clock: Callable[[float], float] | None = None,
    wall_until: Callable[[float, float], float] | None = None,
    moved: asyncio.Event | None = None,
) -> None:
    """Call each `job(now)` (now: loop time) every `period` seconds of `clock`, in one task,
    until `stop()`.

    jobs: (period, job) pairs, period > 0, in seconds of `clock(loop_time)` (default: the
    loop's own); `wall_until(value, loop_time)` is how many loop seconds until the clock
    reads value; `moved` is set when the clock changes pace (a robot's motion step), which
    wakes the task. phase in [0, 1): the
    first call of each job comes `phase * period` after the start, so that jobs of equal
    period share their wake-ups and robots with different phases spread theirs. A job
    runs at most once per wake-up, its next call kept on its grid: a jump over several
    periods (or a late wake-up) is one call, not a burst.
    """
    loop = asyncio.get_running_loop()
    clock = clock or (lambda t: t)
    wall_until = wall_until or (lambda value, t: value - t)
    start = clock(loop.time())
    due = [start + phase * period for period, _ in jobs]
    while True:
        delay = wall_until(min(due), loop.time())
        if delay > 0:
            if moved is None:
                await asyncio.sleep(delay)
            else:
                moved.clear()
                try:
                    async with asyncio.timeout(delay):
                        await moved.wait()
                except TimeoutError:
                    pass
        if stop():
            return
        wall_now = loop.time()
        now = clock(wall_now)
        for i, (period, job) in enumerate(jobs):
            if due[i] <= now:
                job(wall_now)
                due[i] += period * (math.floor((now - due[i]) / period) + 1)
