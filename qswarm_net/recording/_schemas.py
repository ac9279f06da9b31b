"""JSON Schemas of the message kinds, generated from the protocol's declared message fields.

One schema per kind, named `qswarm.<Class>` (schema encoding `jsonschema`). It describes the
message's fields as a JSON object; the recording stores the msgpack wire frame, and
`message_to_json` gives the JSON object the schema describes (what a JSON export writes).
"""

from __future__ import annotations

import enum
import inspect
import json
import sys
import types
import typing
from functools import cache
from typing import Any

import msgspec
import numpy as np

from protocol import MESSAGE_CLASSES, U32_MAX, Amplitudes, Message, Reals, RobotIds

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "msgpack"
SCHEMA_PREFIX = "qswarm."
WIRE_LAYOUT = (
    "msgpack array [version, kind, sender, seq, stamp_ns, body]; body = the fields in "
    "x-qswarm.wire_order; vectors travel as bin (see the protocol's codec)"
)

# Element type of each vector field type (the value is a numpy array).
_VECTOR_ELEMENTS: dict[Any, str] = {Amplitudes: "complex", RobotIds: "uint32", Reals: "float"}

_NUMBER = {"type": "number"}
_COMPLEX_VECTOR = {
    "type": "object",
    "description": "complex vector as its real and imaginary parts",
    "properties": {
        "real": {"type": "array", "items": _NUMBER},
        "imag": {"type": "array", "items": _NUMBER},
    },
    "required": ["real", "imag"],
}


def schema_name(kind: int) -> str:
    """`qswarm.<Class>` for a kind code (KeyError for an unknown kind)."""
    return SCHEMA_PREFIX + MESSAGE_CLASSES[kind].__name__


def _field_schema(name: str, annotation: Any) -> dict:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(annotation) if a is not type(None)]
        inner = _field_schema(name, options[0]) if len(options) == 1 else {}
        return {"anyOf": [inner, {"type": "null"}]}
    if annotation is bool:
        return {"type": "boolean"}
    if inspect.isclass(annotation) and issubclass(annotation, enum.IntEnum):
        members = list(annotation)
        return {
            "type": "integer",
            "enum": [int(m) for m in members],
            "description": f"{annotation.__name__}: "
            + ", ".join(f"{int(m)} {m.name}" for m in members),
        }
    if annotation is int:
        return {"type": "integer", "minimum": 0, "maximum": U32_MAX}
    if annotation is float:
        return dict(_NUMBER)
    if annotation is str:
        return {"type": "string"}
    if annotation is bytes:
        return {"type": "string", "contentEncoding": "base64"}
    if annotation in _VECTOR_ELEMENTS:
        element = _VECTOR_ELEMENTS[annotation]
        if element == "complex":
            return json.loads(json.dumps(_COMPLEX_VECTOR))
        uint32 = {"type": "integer", "minimum": 0, "maximum": U32_MAX}
        items = uint32 if element == "uint32" else _NUMBER
        return {"type": "array", "items": dict(items)}
    return {}


_BOUNDS = {"ge": "minimum", "le": "maximum", "gt": "exclusiveMinimum", "lt": "exclusiveMaximum"}


def _declared(info: Any) -> dict:
    """What a message field declares about itself (msgspec Meta): its description, and the
    bounds of an int or float (a float bound of +-F64_MAX only says "finite": left out)."""
    out: dict = {}
    if isinstance(info, msgspec.inspect.Metadata):
        out.update(info.extra_json_schema or {})
        info = info.type
    if isinstance(info, (msgspec.inspect.IntType, msgspec.inspect.FloatType)):
        for attr, key in _BOUNDS.items():
            bound = getattr(info, attr)
            if bound is not None and abs(bound) < sys.float_info.max:
                out[key] = bound
    return out


@cache
def _schema_json(kind: int) -> str:
    cls = MESSAGE_CLASSES[kind]
    hints = typing.get_type_hints(cls)
    fields = msgspec.structs.fields(cls)
    declared = {f.name: f.type for f in msgspec.inspect.type_info(cls).fields}
    properties = {
        f.name: _field_schema(f.name, hints[f.name]) | _declared(declared[f.name])
        for f in fields
    }
    required = [f.name for f in fields if f.required]
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": schema_name(kind),
        "description": inspect.cleandoc(cls.__doc__ or cls.__name__),
        "type": "object",
        "properties": properties,
        "required": required,
        "x-qswarm": {
            "kind": kind,
            "family": cls.FAMILY.value,
            "wire_order": [f.name for f in fields],
            "wire": WIRE_LAYOUT,
        },
    }
    return json.dumps(schema, indent=1, sort_keys=False)


def schema_for(kind: int) -> dict:
    """The JSON Schema (a fresh dict) of message kind `kind`; KeyError for an unknown kind."""
    return json.loads(_schema_json(kind))


def schema_bytes(kind: int) -> bytes:
    """The JSON Schema of `kind` as UTF-8 bytes, as stored in a recording's Schema record."""
    return _schema_json(kind).encode()


def _json_value(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return int(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "c":
            return {"real": value.real.tolist(), "imag": value.imag.tolist()}
        return value.tolist()
    if isinstance(value, bytes):
        import base64

        return base64.b64encode(value).decode()
    return value


def message_to_json(message: Message) -> dict:
    """The JSON object of a message's fields, as its schema describes it."""
    return {f.name: _json_value(getattr(message, f.name)) for f in msgspec.structs.fields(message)}
