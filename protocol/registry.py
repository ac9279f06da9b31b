"""The one map from kind codes to message classes."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from protocol.enums import Family
from protocol.errors import ProtocolError
from protocol.messages import (
    ConsensusValue,
    Decision,
    ErrorAlert,
    FormationUpdate,
    GlobalAlert,
    LandmarkDetected,
    LoadTransfer,
    LowBattery,
    MapFragment,
    MissionComplete,
    MissionPause,
    MissionResume,
    MissionStart,
    MixingUpdate,
    MoveIntent,
    ObstacleDetected,
    PositionUpdate,
    ResourceAvailable,
    RoleAssignment,
    RoundSummary,
    StateReport,
    StatusUpdate,
    TargetCloud,
    TaskAnnounce,
    TaskClaim,
    TaskComplete,
    TaskStatus,
)

Message = (
    StatusUpdate | ErrorAlert | LowBattery
    | PositionUpdate | MapFragment | LandmarkDetected
    | TaskAnnounce | TaskClaim | TaskStatus | TaskComplete
    | MoveIntent | ObstacleDetected | FormationUpdate
    | ConsensusValue | Decision
    | ResourceAvailable | RoleAssignment | LoadTransfer
    | MissionStart | MissionPause | MissionResume | MissionComplete | GlobalAlert
    | StateReport | MixingUpdate | TargetCloud | RoundSummary
)  # fmt: skip
"""Any message of the protocol."""

MESSAGE_CLASSES: Mapping[int, type[Message]] = MappingProxyType(
    {cls.KIND: cls for cls in Message.__args__}  # type: ignore[attr-defined]
)
"""Kind code -> message class, in kind order."""

FAMILY_OF_KIND: Mapping[int, Family] = MappingProxyType(
    {cls.KIND: cls.FAMILY for cls in Message.__args__}  # type: ignore[attr-defined]
)
"""Kind code -> the family its class declares (fixed: derived from the classes once)."""

if len(MESSAGE_CLASSES) != len(Message.__args__):  # type: ignore[attr-defined]
    raise RuntimeError("two message classes share a kind code")


def message_class(kind: int) -> type[Message]:
    """The message class of kind code `kind`.

    Raises ProtocolError("kind", ...) for a code that is not assigned.
    """
    try:
        return MESSAGE_CLASSES[kind]
    except (KeyError, TypeError):
        raise ProtocolError("kind", f"unknown kind {kind!r}") from None


def kind_of(cls_or_msg: type[Message] | Message) -> int:
    """The kind code of a message class or message.

    Raises ProtocolError("kind", ...) for anything that is not a protocol message.
    """
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    kind = getattr(cls, "KIND", None)
    if type(kind) is not int or MESSAGE_CLASSES.get(kind) is not cls:
        raise ProtocolError("kind", f"{cls.__name__} is not a protocol message")
    return kind
