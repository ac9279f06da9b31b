"""The one place where Zenoh's threads hand samples to the asyncio event loop."""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from collections.abc import Callable
from typing import Any


class ThreadBridge:
    """A bounded hand-off from Zenoh callback threads into one event loop.

    `push` and `push_many` run on Zenoh's or an intake thread: they touch nothing of asyncio
    but `call_soon_threadsafe`, never block, and when the loop has fallen `capacity` items
    behind they drop the items and count them. Items reach
    `dispatch` on the loop thread, in arrival order, in batches: one `call_soon_threadsafe`
    wakes the loop for everything that arrived meanwhile.
    """

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        dispatch: Callable[[Any], None],
        *,
        capacity: int,
    ) -> None:
        self._loop = loop
        self._dispatch = dispatch
        self._capacity = capacity
        self._lock = threading.Lock()
        self._items: deque[Any] = deque()
        self._scheduled = False
        self._closed = False
        self.dropped = 0
        self.passed = 0

    def push(self, item: Any) -> None:
        """Hand one item to the loop (any thread). Drops and counts when full or closed."""
        self.push_many([item])

    def push_many(self, items: list[Any]) -> None:
        """Hand several items to the loop at once (any thread): one lock, at most one wake.
        What does not fit below `capacity` is dropped and counted."""
        with self._lock:
            if self._closed:
                self.dropped += len(items)
                return
            room = self._capacity - len(self._items)
            if room < len(items):
                self.dropped += len(items) - max(room, 0)
                items = items[: max(room, 0)]
            self._items.extend(items)
            if self._scheduled or not self._items:
                return
            self._scheduled = True
        try:
            self._loop.call_soon_threadsafe(self._drain)
        except RuntimeError:  # the loop is closed: we are shutting down
            with self._lock:
                self._closed = True
                self.dropped += len(self._items)
                self._items.clear()

    def _drain(self) -> None:
        with self._lock:
            items = self._items
            self._items = deque()
            self._scheduled = False
        self.passed += len(items)
        dispatch = self._dispatch
        for item in items:
            dispatch(item)

    def close(self) -> None:
        """Stop accepting items; what is still queued is discarded (and counted)."""
        with self._lock:
            self._closed = True
            self.dropped += len(self._items)
            self._items.clear()
