"""Motion and collision-avoidance messages (family MOTION): kinds 30-32."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family
from protocol.messages._base import Message
from protocol.messages._fields import U32, Finite, NonNegative

__all__ = ["FORMATIONS", "FormationUpdate", "MoveIntent", "ObstacleDetected"]


class MoveIntent(Message):
    """Where a robot is about to go, for neighbours to avoid it."""

    KIND: ClassVar[int] = 30
    FAMILY: ClassVar[Family] = Family.MOTION
    x: Annotated[Finite, Meta(description="next waypoint, m, along x")]
    y: Annotated[Finite, Meta(description="next waypoint, m, along y")]
    vx: Annotated[Finite, Meta(description="planned velocity, m/s, along x")]
    vy: Annotated[Finite, Meta(description="planned velocity, m/s, along y")]
    horizon_s: Annotated[NonNegative, Meta(description="how long the intent holds, s")]


class ObstacleDetected(Message):
    """An obstacle a robot has seen, as a disc."""

    KIND: ClassVar[int] = 31
    FAMILY: ClassVar[Family] = Family.MOTION
    x: Annotated[Finite, Meta(description="centre, m, along x")]
    y: Annotated[Finite, Meta(description="centre, m, along y")]
    radius: Annotated[NonNegative, Meta(description="radius, m")]


FORMATIONS = {0: "none", 1: "line", 2: "wedge", 3: "circle", 4: "grid"}
"""The `FormationUpdate.formation` codes."""


class FormationUpdate(Message):
    """A robot's place in a formation."""

    KIND: ClassVar[int] = 32
    FAMILY: ClassVar[Family] = Family.MOTION
    formation: Annotated[
        int, Meta(ge=0, le=4, description="0 none, 1 line, 2 wedge, 3 circle, 4 grid")
    ]
    slot: Annotated[U32, Meta(description="the robot's index in the formation")]
    spacing: Annotated[NonNegative, Meta(description="distance between neighbours, m")]
