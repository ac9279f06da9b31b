"""Global coordination messages (family GLOBAL): kinds 60-64, all on `qswarm/<swarm>/global`."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family
from protocol.messages._base import Message
from protocol.messages._checks import text
from protocol.messages._fields import U32, Finite, Level, Text

__all__ = ["GlobalAlert", "MissionComplete", "MissionPause", "MissionResume", "MissionStart"]

_MISSION = Meta(description="the mission")


class MissionStart(Message):
    """The coordinator starts a mission."""

    KIND: ClassVar[int] = 60
    FAMILY: ClassVar[Family] = Family.GLOBAL
    mission_id: Annotated[U32, _MISSION]
    target_x: Annotated[Finite, Meta(description="where the target is believed to be, m, along x")]
    target_y: Annotated[Finite, Meta(description="where the target is believed to be, m, along y")]


class MissionPause(Message):
    """The coordinator pauses a mission."""

    KIND: ClassVar[int] = 61
    FAMILY: ClassVar[Family] = Family.GLOBAL
    mission_id: Annotated[U32, _MISSION]


class MissionResume(Message):
    """The coordinator resumes a paused mission."""

    KIND: ClassVar[int] = 62
    FAMILY: ClassVar[Family] = Family.GLOBAL
    mission_id: Annotated[U32, _MISSION]


class MissionComplete(Message):
    """The coordinator ends a mission."""

    KIND: ClassVar[int] = 63
    FAMILY: ClassVar[Family] = Family.GLOBAL
    mission_id: Annotated[U32, _MISSION]
    success: Annotated[bool, Meta(description="True if the swarm converged on the target")]


class GlobalAlert(Message):
    """An alert to the whole swarm."""

    KIND: ClassVar[int] = 64
    FAMILY: ClassVar[Family] = Family.GLOBAL
    level: Annotated[Level, Meta(description="0 info, 1 warning, 2 error, 3 critical")]
    code: Annotated[U32, Meta(description="alert code")]
    text: Annotated[Text, Meta(description="human-readable, at most 64 bytes of UTF-8")]

    def __post_init__(self) -> None:
        text(self, "text")
