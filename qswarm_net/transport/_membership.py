"""Presence of robots and the coordinator, as Zenoh liveliness tokens report it."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class MembershipEvent:
    """A node joined (`joined` True) or left the swarm. `role` is "robot" or "coordinator"."""

    role: str
    node_id: int
    joined: bool


class Membership:
    """The live robots and coordinator of one swarm, fed by liveliness samples on the loop.

    No heartbeats: a node is a member while its token lives; Zenoh withdraws the token
    when the node undeclares it, its session closes, or its link's lease expires.
    """

    def __init__(self) -> None:
        self._robots: set[int] = set()
        self.coordinator_alive = False
        self._watchers: list[Callable[[MembershipEvent], None]] = []
        self._changed = asyncio.Event()

    def robots(self) -> frozenset[int]:
        """The ids of the robots alive now (a copy: O(N))."""
        return frozenset(self._robots)

    @property
    def robot_count(self) -> int:
        """How many robots are alive now (O(1))."""
        return len(self._robots)

    def update(self, role: str, node_id: int, joined: bool) -> None:
        if role == "coordinator":
            if self.coordinator_alive == joined:
                return
            self.coordinator_alive = joined
        elif joined:
            if node_id in self._robots:
                return
            self._robots.add(node_id)
        else:
            if node_id not in self._robots:
                return
            self._robots.discard(node_id)
        event = MembershipEvent(role, node_id, joined)
        for watcher in tuple(self._watchers):
            watcher(event)
        self._changed.set()
        self._changed = asyncio.Event()

    def watch(self, callback: Callable[[MembershipEvent], None]) -> Callable[[], None]:
        """Call `callback(event)` on the loop for every join and leave; returns an unwatch."""
        self._watchers.append(callback)

        def unwatch() -> None:
            if callback in self._watchers:
                self._watchers.remove(callback)

        return unwatch

    async def wait_joining(self, count: int, stall_s: float) -> None:
        """Wait until at least `count` robots are alive, for as long as they keep coming:
        TimeoutError once no robot has joined for `stall_s` seconds (a large swarm takes
        longer to come together than a small one, and is not stuck while it still grows)."""
        while self.robot_count < count:
            before = self.robot_count
            async with asyncio.timeout(stall_s):
                while self.robot_count <= before:
                    await self._changed.wait()

    async def wait_for(self, predicate: Callable[[Membership], bool], timeout: float) -> None:
        """Wait until `predicate(self)` holds; raises TimeoutError after `timeout` seconds."""
        async with asyncio.timeout(timeout):
            while not predicate(self):
                await self._changed.wait()
