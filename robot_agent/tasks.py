"""Task claiming: bid for the nearest open task, yield to a better bid, do the work.

A bid is (cost, robot id), cost = the robot's distance to the task in m; the lowest bid
wins, ties go to the lower id. Every robot hears every bid on the task family, so all of
them reach the same verdict without a referee. Pure logic: the agent feeds it what it hears
and publishes what it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol import TaskClaim, TaskComplete, TaskState, TaskStatus

Message = TaskClaim | TaskStatus | TaskComplete

MAX_UNANNOUNCED = 1024
"""Tasks a robot remembers only from bids or completions heard before their announcement;
beyond that the oldest is forgotten, so that a flood of claims for made-up tasks costs a
bounded table."""


@dataclass(slots=True)
class _Task:
    task_id: int
    x: float
    y: float
    expires_at: float  # modelled s; inf = no deadline
    best_other: tuple[float, int] | None = None  # lowest bid heard from another robot
    closed: bool = False  # completed by someone, or failed
    announced: bool = True  # False: only bids heard so far


class TaskBoard:
    """The tasks one robot knows of, and the one it holds (`current`, done to `progress`).

    `rate` is the fraction of a task done per `step()` (one step per round). Times `now`
    are modelled seconds on any monotonic clock the caller keeps. At most
    `max_unannounced` tasks known only from bids are kept (the oldest is forgotten).
    """

    __slots__ = ("_bid", "_heard_only", "_tasks", "current", "max_unannounced", "progress",
                 "rate", "robot_id")

    def __init__(self, robot_id: int, *, rate: float = 0.25,
                 max_unannounced: int = MAX_UNANNOUNCED) -> None:
        self.robot_id = robot_id
        self.rate = rate
        self.current: int | None = None
        self.progress = 0.0
        self._bid: tuple[float, int] | None = None
        self._tasks: dict[int, _Task] = {}
        self._heard_only: dict[int, None] = {}  # unannounced task ids, oldest first
        self.max_unannounced = max_unannounced

    def __len__(self) -> int:
        """Tasks in the table (announced or only heard of)."""
        return len(self._tasks)

    def _heard_of(self, task: _Task) -> _Task:
        """Remember a task known only from a bid or a completion (bounded)."""
        heard = self._heard_only
        while len(heard) >= self.max_unannounced:
            oldest = next(iter(heard))
            del heard[oldest]
            self._tasks.pop(oldest, None)
        heard[task.task_id] = None
        self._tasks[task.task_id] = task
        return task

    @property
    def known(self) -> frozenset[int]:
        """Ids of the tasks announced and not closed."""
        return frozenset(t.task_id for t in self._tasks.values() if t.announced and not t.closed)

    def announce(self, task_id: int, x: float, y: float, deadline_s: float, *, now: float) -> None:
        """Record a TaskAnnounce (a repeated announcement changes nothing)."""
        task = self._tasks.get(task_id)
        if task is not None and task.announced:
            return
        expires = now + deadline_s if deadline_s > 0.0 else math.inf
        if task is None:
            self._tasks[task_id] = _Task(task_id, x, y, expires)
        else:  # bids arrived before the announcement
            task.x, task.y, task.expires_at, task.announced = x, y, expires, True
            self._heard_only.pop(task_id, None)

    def choose(self, x: float, y: float, *, now: float) -> TaskClaim | None:
        """Bid for the nearest open task this robot would win, if it holds none.

        Returns the TaskClaim to publish, or None (busy, or no task it can win).
        """
        if self.current is not None:
            return None
        best: tuple[float, int] | None = None
        for task in self._tasks.values():
            if task.closed or not task.announced or task.expires_at <= now:
                continue
            cost = math.hypot(task.x - x, task.y - y)
            if task.best_other is not None and task.best_other < (cost, self.robot_id):
                continue
            if best is None or (cost, task.task_id) < best:
                best = (cost, task.task_id)
        if best is None:
            return None
        cost, task_id = best
        self.current, self.progress = task_id, 0.0
        self._bid = (cost, self.robot_id)
        return TaskClaim(task_id, cost)

    def hear_claim(self, task_id: int, cost: float, robot_id: int) -> bool:
        """Record another robot's bid; returns True if this robot yielded its task to it."""
        if robot_id == self.robot_id:
            return False
        task = self._tasks.get(task_id)
        if task is None:  # a bid before (or without) the announcement: remember it
            task = self._heard_of(_Task(task_id, math.nan, math.nan, math.inf, announced=False))
        bid = (cost, robot_id)
        if task.best_other is None or bid < task.best_other:
            task.best_other = bid
        if self.current == task_id and self._bid is not None and bid < self._bid:
            self._drop()
            return True
        return False

    def hear_complete(self, task_id: int) -> bool:
        """Record that someone finished `task_id`; returns True if it was this robot's."""
        task = self._tasks.get(task_id)
        if task is None:  # finished before we heard of it: a late announcement stays closed
            self._heard_of(_Task(task_id, math.nan, math.nan, math.inf, closed=True,
                                 announced=False))
        else:
            task.closed = True
        if self.current == task_id:
            self._drop()
            return True
        return False

    def step(self, *, now: float) -> list[Message]:
        """Work one round on the held task: TaskStatus, then TaskComplete when done.

        A held task past its deadline fails (TaskStatus FAILED, TaskComplete(False)).
        """
        if self.current is None:
            return []
        task = self._tasks[self.current]
        task_id = self.current
        if task.expires_at <= now:
            out: list[Message] = [
                TaskStatus(task_id, TaskState.FAILED, self.progress),
                TaskComplete(task_id, False),
            ]
            task.closed = True
            self._drop()
            return out
        self.progress = min(1.0, self.progress + self.rate)
        if self.progress >= 1.0:
            task.closed = True
            self._drop()
            return [TaskStatus(task_id, TaskState.DONE, 1.0), TaskComplete(task_id, True)]
        return [TaskStatus(task_id, TaskState.IN_PROGRESS, self.progress)]

    def _drop(self) -> None:
        self.current, self.progress, self._bid = None, 0.0, None
