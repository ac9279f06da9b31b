"""The message classes, one per kind, grouped by family (each module lists its own)."""

from protocol.messages import info, localization, mission, motion, quantum, roles, status, task
from protocol.messages._base import Message
from protocol.messages._fields import MAX_TEXT_BYTES, U32_MAX, Amplitudes, Reals, RobotIds
from protocol.messages.info import *  # noqa: F403
from protocol.messages.localization import *  # noqa: F403
from protocol.messages.mission import *  # noqa: F403
from protocol.messages.motion import *  # noqa: F403
from protocol.messages.quantum import *  # noqa: F403
from protocol.messages.roles import *  # noqa: F403
from protocol.messages.status import *  # noqa: F403
from protocol.messages.task import *  # noqa: F403

FAMILY_MODULES = (status, localization, task, motion, info, roles, mission, quantum)
"""The modules of the message families; each one's `__all__` names its classes and limits."""

__all__ = [
    "MAX_TEXT_BYTES",
    "U32_MAX",
    "Amplitudes",
    "Message",
    "Reals",
    "RobotIds",
    *(name for module in FAMILY_MODULES for name in module.__all__),
]
