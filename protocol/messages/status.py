"""Status and health messages (family STATUS): kinds 1-3."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family, RobotMode
from protocol.messages._base import Message
from protocol.messages._checks import text
from protocol.messages._fields import U32, Fraction, Level, NonNegative, Text

__all__ = ["ErrorAlert", "LowBattery", "StatusUpdate"]


class StatusUpdate(Message):
    """A robot's health, published on a timer."""

    KIND: ClassVar[int] = 1
    FAMILY: ClassVar[Family] = Family.STATUS
    battery: Annotated[Fraction, Meta(description="state of charge, fraction 0..1")]
    mode: Annotated[RobotMode, Meta(description="what the robot is doing (RobotMode code)")]
    error_code: Annotated[U32, Meta(description="0 = none, else a device-specific code")]


class ErrorAlert(Message):
    """A fault a robot reports once, when it happens."""

    KIND: ClassVar[int] = 2
    FAMILY: ClassVar[Family] = Family.STATUS
    error_code: Annotated[U32, Meta(description="device-specific fault code")]
    severity: Annotated[Level, Meta(description="0 info, 1 warning, 2 error, 3 critical")]
    text: Annotated[Text, Meta(description="human-readable, at most 64 bytes of UTF-8")]

    def __post_init__(self) -> None:
        text(self, "text")


class LowBattery(Message):
    """A robot whose battery runs low."""

    KIND: ClassVar[int] = 3
    FAMILY: ClassVar[Family] = Family.STATUS
    battery: Annotated[Fraction, Meta(description="state of charge, fraction 0..1")]
    time_left_s: Annotated[NonNegative, Meta(description="estimated run time left, s")]
