"""The JSON Schemas of a recording, against the protocol's declared message fields."""

from __future__ import annotations

import enum
import json
import typing

import msgspec
import numpy as np
import pytest

from protocol import (
    MESSAGE_CLASSES,
    Encoding,
    MixingUpdate,
    PositionUpdate,
    RobotMode,
    StateReport,
    StatusUpdate,
    TaskState,
    TaskStatus,
)
from qswarm_net.recording import message_to_json, schema_for, schema_name
from qswarm_net.recording._schemas import schema_bytes

KINDS = sorted(MESSAGE_CLASSES)

JSON_TYPES = {"integer": int, "number": (int, float), "string": str, "boolean": bool,
              "array": list, "object": dict, "null": type(None)}


def conforms(value: object, schema: dict) -> bool:
    """A small JSON Schema check (type, enum, anyOf, properties, items, required)."""
    if "anyOf" in schema:
        return any(conforms(value, option) for option in schema["anyOf"])
    if "type" in schema:
        expected = JSON_TYPES[schema["type"]]
        if isinstance(value, bool) and schema["type"] in ("integer", "number"):
            return False
        if not isinstance(value, expected):
            return False
    if "enum" in schema and value not in schema["enum"]:
        return False
    if isinstance(value, dict):
        if any(name not in value for name in schema.get("required", ())):
            return False
        props = schema.get("properties", {})
        return all(conforms(v, props[k]) for k, v in value.items() if k in props)
    if isinstance(value, list) and "items" in schema:
        return all(conforms(v, schema["items"]) for v in value)
    return True


@pytest.mark.parametrize("kind", KINDS)
def test_schema_lists_the_dataclass_fields_in_wire_order(kind):
    cls = MESSAGE_CLASSES[kind]
    schema = schema_for(kind)
    fields = [f.name for f in msgspec.structs.fields(cls)]
    assert schema["title"] == f"qswarm.{cls.__name__}" == schema_name(kind)
    assert schema["type"] == "object"
    assert list(schema["properties"]) == fields
    assert schema["x-qswarm"]["wire_order"] == fields
    assert schema["x-qswarm"]["kind"] == kind
    assert schema["x-qswarm"]["family"] == cls.FAMILY.value
    required = [f.name for f in msgspec.structs.fields(cls) if f.required]
    assert schema["required"] == required
    assert json.loads(schema_bytes(kind)) == schema


@pytest.mark.parametrize("kind", KINDS)
def test_scalar_field_types_follow_the_annotations(kind):
    cls = MESSAGE_CLASSES[kind]
    hints = typing.get_type_hints(cls)
    props = schema_for(kind)["properties"]
    for f in msgspec.structs.fields(cls):
        hint = hints[f.name]
        if hint is bool:
            assert props[f.name]["type"] == "boolean"
        elif isinstance(hint, type) and issubclass(hint, enum.IntEnum):
            assert props[f.name]["enum"] == [m.value for m in hint]
        elif hint is int:
            assert props[f.name]["type"] == "integer"
        elif hint is float:
            assert props[f.name]["type"] == "number"
        elif hint is str:
            assert props[f.name]["type"] == "string"


def test_message_json_conforms_to_its_schema():
    rng = np.random.default_rng(11)
    psi = rng.normal(size=8) + 1j * rng.normal(size=8)
    psi /= np.linalg.norm(psi)
    target = np.full(4, 0.5)
    messages = [
        StateReport(4, Encoding.PLANE_S, psi, 1.0, -2.0, 0.5),
        MixingUpdate(4, target, np.array([3, 70000]), np.array([0.25, 0.5])),
        PositionUpdate(1.0, 2.0, 0.5),
        PositionUpdate(1.0, 2.0, 0.5, np.eye(3).ravel()),
        StatusUpdate(0.5, RobotMode.FAULT, 9),
        TaskStatus(2, TaskState.DONE, 1.0),
    ]
    for m in messages:
        doc = message_to_json(m)
        assert conforms(doc, schema_for(m.KIND)), (type(m).__name__, doc)
        json.dumps(doc)  # plain JSON, nothing numpy left
    state = message_to_json(messages[0])
    amplitudes = np.array(state["amplitudes"]["real"]) + 1j * np.array(state["amplitudes"]["imag"])
    np.testing.assert_allclose(amplitudes, psi)
    assert message_to_json(messages[1])["robot_ids"] == [3, 70000]
    assert message_to_json(messages[4])["mode"] == int(RobotMode.FAULT)
    assert message_to_json(messages[2])["covariance"] is None


def test_conforms_rejects_what_does_not_fit():
    schema = schema_for(StatusUpdate.KIND)
    assert not conforms({"battery": 0.5, "mode": 99, "error_code": 0}, schema)
    assert not conforms({"battery": "full", "mode": 1, "error_code": 0}, schema)
    assert not conforms({"battery": 0.5, "mode": 1}, schema)
