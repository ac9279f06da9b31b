"""`AgentContext`: what the runtime gives a robot's code (`qswarm_net.robots.RobotContext`),
on the robot's own state, outbox and modelled clock."""

from __future__ import annotations

import asyncio
import logging
from collections import Counter
from collections.abc import Callable
from typing import Any

from protocol import keys
from robot_agent._io import Outbox
from robot_agent._state import RobotState

__all__ = ["AgentContext"]


class _Every:
    """A repeating timer of the modelled clock."""

    def __init__(self, loop: asyncio.AbstractEventLoop, wall_s: float,
                 callback: Callable[[], None]) -> None:
        self._loop, self._wall_s, self._callback = loop, wall_s, callback
        self._handle = loop.call_later(wall_s, self._fire)

    def _fire(self) -> None:
        self._handle = self._loop.call_later(self._wall_s, self._fire)
        self._callback()

    def cancel(self) -> None:
        self._handle.cancel()


class AgentContext:
    """The `RobotContext` of the robot whose state is `state` and radio `outbox`."""

    def __init__(self, state: RobotState, outbox: Outbox, config: Any) -> None:
        self._s = state
        self._outbox = outbox
        self.robot_id = state.robot_id
        self.mission = config
        self.log = logging.getLogger(f"robot_agent.{keys.robot_name(state.robot_id)}")
        self._timers: list[Any] = []

    def now(self) -> float:
        return self._s.clock(asyncio.get_running_loop().time())

    def every(self, period_s: float, callback: Callable[[], None]) -> Any:
        if not period_s > 0:
            raise ValueError(f"period_s {period_s!r} is not > 0 s")
        timer = _Every(asyncio.get_running_loop(), self._s.wall(period_s), callback)
        self._timers.append(timer)
        return timer

    def after(self, delay_s: float, callback: Callable[[], None]) -> Any:
        timer = asyncio.get_running_loop().call_later(self._s.wall(max(delay_s, 0.0)), callback)
        self._timers.append(timer)
        return timer

    def publish(self, message: Any) -> None:
        self._outbox.put(message)

    def neighbours(self) -> dict[int, tuple[float, float]]:
        heard = list(self._s.heard.items())  # one step: off-loop handlers write to it
        return {j: (x, y) for j, (x, y, _) in heard}

    @property
    def counters(self) -> Counter[str]:
        return self._s.counters

    def cancel_timers(self) -> None:
        """Cancel every timer the robot's code started (the robot has stopped)."""
        for timer in self._timers:
            timer.cancel()
        self._timers.clear()
