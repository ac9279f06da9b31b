"""Role and resource messages (family ROLES): kinds 50-52."""

from __future__ import annotations

from typing import Annotated, ClassVar

from msgspec import Meta

from protocol.enums import Family, Role
from protocol.messages._base import Message
from protocol.messages._fields import U32, NonNegative

__all__ = ["LoadTransfer", "ResourceAvailable", "RoleAssignment"]


class ResourceAvailable(Message):
    """A resource a robot can share."""

    KIND: ClassVar[int] = 50
    FAMILY: ClassVar[Family] = Family.ROLES
    resource: Annotated[U32, Meta(description="resource type code")]
    amount: Annotated[NonNegative, Meta(description="how much (unit set by the resource)")]


class RoleAssignment(Message):
    """A role given to a robot."""

    KIND: ClassVar[int] = 51
    FAMILY: ClassVar[Family] = Family.ROLES
    robot_id: Annotated[U32, Meta(description="the robot (0 = the coordinator)")]
    role: Annotated[Role, Meta(description="its role (Role code)")]


class LoadTransfer(Message):
    """Work handed to another robot."""

    KIND: ClassVar[int] = 52
    FAMILY: ClassVar[Family] = Family.ROLES
    to_robot: Annotated[U32, Meta(description="receiving robot id")]
    task_id: Annotated[U32, Meta(description="the task")]
    amount: Annotated[
        NonNegative, Meta(description="share of the task handed over (unit set by the task)")
    ]
