"""The one map from kind codes to message classes, built from the classes themselves."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from protocol.enums import Family
from protocol.errors import ProtocolError
from protocol.messages import FAMILY_MODULES, Message

__all__ = ["FAMILY_OF_KIND", "MESSAGE_CLASSES", "Message", "kind_of", "message_class"]


def _classes() -> list[type[Message]]:
    found = [
        obj
        for module in FAMILY_MODULES
        for obj in (getattr(module, name) for name in module.__all__)
        if isinstance(obj, type) and issubclass(obj, Message)
    ]
    kinds = [cls.KIND for cls in found]
    if len(set(kinds)) != len(kinds):
        raise RuntimeError("two message classes share a kind code")
    return sorted(found, key=lambda cls: cls.KIND)


MESSAGE_CLASSES: Mapping[int, type[Message]] = MappingProxyType(
    {cls.KIND: cls for cls in _classes()}
)
"""Kind code -> message class, in kind order."""

FAMILY_OF_KIND: Mapping[int, Family] = MappingProxyType(
    {kind: cls.FAMILY for kind, cls in MESSAGE_CLASSES.items()}
)
"""Kind code -> the family its class declares (fixed: derived from the classes once)."""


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
