"""General information-sharing messages (family INFO): kinds 40-41."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family
from protocol.messages._base import Message
from protocol.messages._fields import U32, Finite

__all__ = ["ConsensusValue", "Decision"]


class ConsensusValue(Message):
    """One robot's current estimate in an iterative consensus."""

    KIND: ClassVar[int] = 40
    FAMILY: ClassVar[Family] = Family.INFO
    topic: Annotated[U32, Meta(description="what is agreed on")]
    value: Annotated[Finite, Meta(description="the estimate (unit set by the topic)")]
    iteration: Annotated[U32, Meta(description="the consensus step")]


class Decision(Message):
    """The value a consensus settled on."""

    KIND: ClassVar[int] = 41
    FAMILY: ClassVar[Family] = Family.INFO
    topic: Annotated[U32, Meta(description="what was agreed on")]
    value: Annotated[Finite, Meta(description="the agreed value (unit set by the topic)")]
    support: Annotated[U32, Meta(description="how many robots agreed")]
