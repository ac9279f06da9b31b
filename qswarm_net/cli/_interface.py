"""A message kind's fields, their descriptions and the JSON the live verbs speak.

Field descriptions come from the message classes: from `msgspec.Meta(description=...)`
when the classes are msgspec Structs that carry them (read with `msgspec.inspect`), else
from the `name: text.` sentences of the class docstring. `message_from_json` builds a
message from the JSON that `qswarm echo --json` prints.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import re
import sys
import typing
from dataclasses import dataclass
from typing import Any

from qswarm_net.errors import ConfigError, ProtocolError

_CONSTRAINTS = ("ge", "gt", "le", "lt", "min_length", "max_length")
_VECTOR_TEXT = {"Amplitudes": "complex vector ([re, im] pairs in JSON)",
                "RobotIds": "vector of integers (robot ids)",
                "Reals": "vector of numbers"}
"""What a vector field's type is to a user (the class names its wire layout)."""
_CONSTANT = re.compile(r"\b[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+\b")
_IMPLEMENTATION = re.compile(r";\s*a read-only .*$")
_DOC_FIELDS = re.compile(r"(?:^|(?<=\. ))((?:[a-z_][a-z0-9_]*, )*[a-z_][a-z0-9_]*): ")
_SENTENCE_END = re.compile(r"\.(?: (?=[A-Z])|$)")


@dataclass(frozen=True, slots=True)
class FieldInfo:
    """One field of a message class, in wire order."""

    name: str
    type: str
    description: str | None
    constraints: dict[str, Any]
    unit: str | None = None


def message_classes() -> dict[int, type]:
    from protocol import MESSAGE_CLASSES

    return dict(MESSAGE_CLASSES)


def resolve_kind(text: str) -> type:
    """The message class named `text` (class name, any case) or of kind code `text`."""
    classes = message_classes()
    if text.isdigit() and int(text) in classes:
        return classes[int(text)]
    for cls in classes.values():
        if cls.__name__.lower() == text.lower():
            return cls
    names = ", ".join(cls.__name__ for cls in classes.values())
    raise ConfigError("kind", f"{text!r} is not a message kind; kinds: {names} (or their codes)")


def field_names(cls: type) -> tuple[str, ...]:
    """The fields of a message class in wire order (a msgspec Struct or a dataclass)."""
    names = getattr(cls, "__struct_fields__", None)
    if names is not None:
        return tuple(names)
    return tuple(f.name for f in dataclasses.fields(cls))


def _type_text(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _type_text(typing.get_args(annotation)[0])
    if origin is not None and type(None) in typing.get_args(annotation):
        inner = [a for a in typing.get_args(annotation) if a is not type(None)]
        return " | ".join(_type_text(a) for a in inner) + " | None"
    if inspect.isclass(annotation):
        if issubclass(annotation, enum.Enum):
            return f"{annotation.__name__} (" + ", ".join(
                f"{m.name} {m.value}" for m in annotation) + ")"
        name = annotation.__name__
        if name in _VECTOR_TEXT:
            return _VECTOR_TEXT[name]
        if annotation is bytes:
            return "bytes (a list of int8 in JSON)"
        return "vector" if name == "ndarray" else name
    return str(annotation).replace("typing.", "")


def user_text(text: str | None) -> str | None:
    """A description as a user reads it: the protocol's constants by their values
    (NORM_TOLERANCE -> 0.001), without how a field is held in memory or on the wire."""
    if not text:
        return text
    import protocol

    def value(match: re.Match) -> str:
        found = getattr(protocol, match.group(0), None)
        if isinstance(found, bool) or not isinstance(found, int | float):
            return match.group(0)
        return f"{found:g}" if isinstance(found, float) else str(found)

    return _IMPLEMENTATION.sub("", _CONSTANT.sub(value, text)).strip()


def summary(cls: type) -> str:
    """The first paragraph of a message class's docstring, on one line."""
    doc = inspect.cleandoc(cls.__doc__ or "")
    return " ".join(doc.split("\n\n", 1)[0].split())


def enum_of(cls: type, name: str) -> type[enum.Enum] | None:
    """The enum class of field `name`, if it is one."""
    annotation = typing.get_type_hints(cls, include_extras=True).get(name)
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    if inspect.isclass(annotation) and issubclass(annotation, enum.Enum):
        return annotation
    return None


def _doc_descriptions(cls: type) -> dict[str, str]:
    """`name: text.` sentences of the class docstring, by field ("x, y: ..." gives both)."""
    text = " ".join(inspect.cleandoc(cls.__doc__ or "").split())
    fields = set(field_names(cls))
    matches = [m for m in _DOC_FIELDS.finditer(text)
               if set(m.group(1).split(", ")) <= fields]
    found: dict[str, str] = {}
    for i, match in enumerate(matches):
        end = matches[i + 1].start() if i + 1 < len(matches) else len(text)
        body = text[match.end():end].strip()
        cut = _SENTENCE_END.search(body)
        body = body[: cut.start()] if cut else body
        for name in match.group(1).split(", "):
            found.setdefault(name, body)
    return found


def _msgspec_details(cls: type) -> dict[str, tuple[str | None, dict[str, Any], str | None]]:
    """(description, constraints, unit) by field, from msgspec's view of a Struct."""
    try:
        import msgspec
        import msgspec.inspect as mi
    except ImportError:
        return {}
    if not (inspect.isclass(cls) and issubclass(cls, msgspec.Struct)):
        return {}
    try:
        info = mi.type_info(cls)
    except Exception:  # a field type msgspec cannot describe: fall back to the docstring
        return {}
    details = {}
    for field in getattr(info, "fields", ()):
        description, unit, kind = None, None, field.type
        while isinstance(kind, mi.Metadata):
            schema = kind.extra_json_schema or {}
            description = schema.get("description", description)
            unit = (kind.extra or {}).get("unit", unit)
            kind = kind.type
        constraints = {name: getattr(kind, name) for name in _CONSTRAINTS
                       if getattr(kind, name, None) is not None}
        details[field.name] = (description, _finite_bounds_dropped(constraints), unit)
    return details


_FINITE = "finite"
"""Marker of a float bounded only by +-sys.float_info.max, i.e. any finite value."""


def _finite_bounds_dropped(constraints: dict[str, Any]) -> dict[str, Any]:
    """The constraints without bounds of +-sys.float_info.max, which only say "finite"
    (NaN fails every bound); with the `_FINITE` key set if there were any."""
    big = sys.float_info.max
    kept = {name: value for name, value in constraints.items()
            if not (type(value) is float and abs(value) == big)}
    if len(kept) < len(constraints):
        kept[_FINITE] = True
    return kept


def field_infos(cls: type) -> list[FieldInfo]:
    """The fields of `cls` with their types, descriptions, constraints and units."""
    hints = typing.get_type_hints(cls, include_extras=True)
    from_msgspec = _msgspec_details(cls)
    from_doc = _doc_descriptions(cls)
    infos = []
    for name in field_names(cls):
        description, constraints, unit = from_msgspec.get(name, (None, {}, None))
        type_text = _type_text(hints.get(name))
        if constraints.pop(_FINITE, False):  # shown with the type: "float (finite)"
            type_text += f" ({_FINITE})"
        infos.append(FieldInfo(name, type_text, user_text(description or from_doc.get(name)),
                               constraints, unit))
    return infos


# -- JSON Schema of the live JSON form ----------------------------------------------------

_COMPLEX_PAIRS = {
    "type": "array",
    "description": "complex vector as [re, im] pairs",
    "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
}
_INT8_ARRAY = {
    "type": "array",
    "description": "bytes as int8 values",
    "items": {"type": "integer", "minimum": -128, "maximum": 127},
}


def _base_schema(cls: type) -> dict:
    """The recording's schema of the kind; else msgspec's; else one of field names alone."""
    try:
        from qswarm_net.recording import schema_for

        return schema_for(cls.KIND)
    except Exception:  # a recording package that cannot describe this class
        pass
    try:
        import msgspec

        schema = msgspec.json.schema(cls)
        return schema.get("$defs", {}).get(cls.__name__, schema)
    except Exception:  # field types msgspec cannot describe either
        return {"title": cls.__name__, "type": "object",
                "properties": {name: {} for name in field_names(cls)},
                "required": list(field_names(cls))}


def json_schema(cls: type) -> dict:
    """The JSON Schema of the message object `echo --json` prints and `pub` reads.

    The recording's schema of the kind, with complex vectors as [re, im] pairs, bytes as
    int8 arrays and the field descriptions filled in; msgspec's own schema when the
    recording package cannot make one.
    """
    import copy

    schema = copy.deepcopy(_base_schema(cls))  # never the recording's own (cached) dict
    if schema.get("description") or cls.__doc__:
        schema["description"] = summary(cls)  # not the notes on equality and hashing
    properties = schema.setdefault("properties", {})
    for info in field_infos(cls):
        prop = properties.get(info.name)
        if prop is None:
            continue
        kind = enum_of(cls, info.name)
        if kind is not None and "enum" in prop:
            # the names beside the codes: `x-enum-names` (as OpenAPI generators read it) and
            # a `oneOf` of titled constants (as JSON Schema validators and editors show it)
            prop["x-enum-names"] = [kind(v).name for v in prop["enum"]]
            prop["oneOf"] = [{"const": v, "title": kind(v).name} for v in prop["enum"]]
        if prop.get("type") == "object" and set(prop.get("properties", {})) == {"real", "imag"}:
            prop.clear()
            prop.update(_COMPLEX_PAIRS)
        elif prop.get("contentEncoding") == "base64":
            prop.clear()
            prop.update(_INT8_ARRAY)
        if info.description:
            prop["description"] = info.description
    return schema


# -- JSON to message ----------------------------------------------------------------------


def _from_json(name: str, annotation: Any, value: Any) -> Any:
    import numpy as np

    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _from_json(name, typing.get_args(annotation)[0], value)
    if origin is not None and type(None) in typing.get_args(annotation):
        if value is None:
            return None
        inner = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _from_json(name, inner[0], value)
    if inspect.isclass(annotation) and issubclass(annotation, enum.Enum) and isinstance(value, str):
        try:
            return annotation[value.upper()]
        except KeyError:
            allowed = ", ".join(m.name for m in annotation)
            raise ConfigError(name, f"{value!r} is not one of {allowed}") from None
    if annotation is bytes and isinstance(value, list):
        return np.asarray(value, dtype=np.int64).astype(np.int8).tobytes()
    if isinstance(value, list) and value and all(
            isinstance(v, list) and len(v) == 2 for v in value):
        pairs = np.asarray(value, dtype=np.float64)
        return pairs[:, 0] + 1j * pairs[:, 1]
    if isinstance(value, dict) and set(value) == {"real", "imag"}:
        return np.asarray(value["real"], dtype=np.float64) + 1j * np.asarray(value["imag"])
    return value


def message_from_json(cls: type, obj: Any) -> Any:
    """A message of class `cls` from a JSON object of its fields (as `echo --json` prints
    them; enums by code or name). Raises ConfigError naming the field."""
    if not isinstance(obj, dict):
        raise ConfigError("json", f"a {cls.__name__} is a JSON object of its fields, "
                                  f"got {type(obj).__name__}")
    names = field_names(cls)
    unknown = sorted(set(obj) - set(names))
    if unknown:
        raise ConfigError("json", f"{cls.__name__} has no field {', '.join(unknown)}; "
                                  f"its fields: {', '.join(names)}")
    hints = typing.get_type_hints(cls, include_extras=True)
    values = {name: _from_json(f"{cls.__name__}.{name}", hints.get(name), value)
              for name, value in obj.items()}
    try:
        return cls(**values)
    except ProtocolError as err:
        raise ConfigError(err.field, err.reason) from err
    except TypeError as err:
        raise ConfigError("json", f"{cls.__name__}: {err}; its fields: {', '.join(names)}"
                          ) from err
