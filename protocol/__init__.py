"""The qswarm-net wire protocol: typed messages, msgpack codec, key expressions."""

from protocol import keys, messages
from protocol.codec import (
    MAX_FRAME_BYTES,
    PROTOCOL_VERSION,
    Envelope,
    decode,
    encode,
    kind_of,
    message_class,
    version_parts,
)
from protocol.enums import Encoding, Family, RobotMode, Role, Strategy, TaskState
from protocol.errors import ProtocolError, QswarmError
from protocol.messages import *  # noqa: F403
from protocol.registry import FAMILY_OF_KIND, MESSAGE_CLASSES

__all__ = [
    "FAMILY_OF_KIND",
    "MAX_FRAME_BYTES",
    "MESSAGE_CLASSES",
    "PROTOCOL_VERSION",
    "Encoding",
    "Envelope",
    "Family",
    "ProtocolError",
    "QswarmError",
    "RobotMode",
    "Role",
    "Strategy",
    "TaskState",
    "decode",
    "encode",
    "keys",
    "kind_of",
    "message_class",
    "version_parts",
    *messages.MESSAGE_NAMES,
]
