"""Task coordination messages (family TASK): kinds 20-23."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family, TaskState
from protocol.messages._base import Message
from protocol.messages._fields import U32, Finite, Fraction, NonNegative

__all__ = ["TaskAnnounce", "TaskClaim", "TaskComplete", "TaskStatus"]

_TASK = Meta(description="the task")


class TaskAnnounce(Message):
    """A new task offered to the swarm."""

    KIND: ClassVar[int] = 20
    FAMILY: ClassVar[Family] = Family.TASK
    task_id: Annotated[U32, _TASK]
    x: Annotated[Finite, Meta(description="where the task is, m, along x")]
    y: Annotated[Finite, Meta(description="where the task is, m, along y")]
    priority: Annotated[U32, Meta(description="larger is more urgent")]
    deadline_s: Annotated[
        NonNegative, Meta(description="time allowed from the announcement, s; 0 = none")
    ]


class TaskClaim(Message):
    """A robot bidding for a task."""

    KIND: ClassVar[int] = 21
    FAMILY: ClassVar[Family] = Family.TASK
    task_id: Annotated[U32, _TASK]
    cost: Annotated[
        NonNegative, Meta(description="the robot's distance to the task, m (lowest wins)")
    ]


class TaskStatus(Message):
    """Progress of a task."""

    KIND: ClassVar[int] = 22
    FAMILY: ClassVar[Family] = Family.TASK
    task_id: Annotated[U32, _TASK]
    state: Annotated[TaskState, Meta(description="where the task is in its life cycle")]
    progress: Annotated[Fraction, Meta(description="fraction done, 0..1")]


class TaskComplete(Message):
    """A task finished, well or not."""

    KIND: ClassVar[int] = 23
    FAMILY: ClassVar[Family] = Family.TASK
    task_id: Annotated[U32, _TASK]
    success: Annotated[bool, Meta(description="True if it was done")]
