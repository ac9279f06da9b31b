"""Fuzzing `decode`: whatever the bytes, only ProtocolError comes out, and quickly."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import msgpack
import pytest

import protocol as p

GOLDEN = json.loads((Path(__file__).parent / "golden" / "frames.json").read_text())
FRAMES = [bytes.fromhex(h) for h in GOLDEN.values()]
SEED = 20240611


def outcome(data: object) -> str:
    """"ok" or "error"; any exception other than ProtocolError fails the test."""
    try:
        env = p.decode(data)  # type: ignore[arg-type]
    except p.ProtocolError as err:
        assert isinstance(err.field, str) and err.field and isinstance(err.reason, str)
        return "error"
    assert isinstance(env, p.Envelope)
    return "ok"


def frame(kind: int, body: object, *, version: object = 1, sender: object = 1, seq: object = 2,
          stamp: object = 3) -> bytes:
    return msgpack.packb([version, kind, sender, seq, stamp, body])


def golden_bodies() -> list[tuple[int, list[object]]]:
    out = []
    for data in FRAMES:
        top = msgpack.unpackb(data)
        out.append((top[1], top[5]))
    return out


@pytest.mark.timeout(60)
def test_every_truncation_is_an_error() -> None:
    for data in FRAMES:
        for cut in range(len(data)):
            assert outcome(data[:cut]) == "error", (data.hex(), cut)


@pytest.mark.timeout(60)
def test_random_bytes() -> None:
    rng = random.Random(SEED)
    for _ in range(2000):
        outcome(rng.randbytes(rng.randrange(0, 120)))
    # random bytes behind a valid array header reach the field checks
    for _ in range(1000):
        kind = bytes([rng.choice([1, 10, 70, 71])])
        outcome(b"\x96\x01" + kind + rng.randbytes(rng.randrange(0, 80)))


@pytest.mark.timeout(60)
def test_flipped_and_mutated_bytes() -> None:
    rng = random.Random(SEED + 1)
    seen = set()
    for _ in range(3000):
        data = bytearray(rng.choice(FRAMES))
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(data))
            if rng.random() < 0.5:
                data[i] ^= 1 << rng.randrange(8)
            else:
                data[i] = rng.randrange(256)
        seen.add(outcome(bytes(data)))
    assert seen == {"ok", "error"}  # some mutations land in values and stay valid


def category(v: object) -> str:
    """The msgpack family of a value: values of another family can never be valid."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (int, float)):
        return "number"
    return type(v).__name__


WRONG_VALUES: list[object] = [
    None, True, False, -1, 2**64 - 1, -(2**63), 1.5, math.nan, math.inf, -math.inf, "x", "é" * 40,
    b"", b"\x00" * 9, [], [1, 2], {}, {"a": 1}, msgpack.ExtType(1, b"z"),
]


@pytest.mark.timeout(60)
def test_wrong_value_in_every_field_and_slot() -> None:
    for kind, body in golden_bodies():
        for i in range(len(body)):
            for bad in WRONG_VALUES:
                mutated = list(body)
                mutated[i] = bad
                result = outcome(frame(kind, mutated))
                if isinstance(bad, float) and not math.isfinite(bad):
                    assert result == "error"
                optional = kind == 10 and i == 3 and bad is None  # covariance may be nil
                if category(bad) != category(body[i]) and not optional:
                    assert result == "error", (kind, i, bad)
        for slot in ("version", "sender", "seq", "stamp"):
            for bad in WRONG_VALUES:
                if not (slot == "stamp" and bad == 2**64 - 1):  # the largest stamp is valid
                    assert outcome(frame(kind, body, **{slot: bad})) == "error", (kind, slot, bad)
        for bad in WRONG_VALUES:
            if bad is not None and not (type(bad) is int and bad in p.MESSAGE_CLASSES):
                assert outcome(frame(bad, body)) == "error"  # type: ignore[arg-type]
        assert outcome(frame(kind, body[:-1])) == "error" or kind == 10  # covariance is optional


HUGE_HEADERS = [
    b"\xdd\xff\xff\xff\xff",  # array 32
    b"\xdc\xff\xff",  # array 16
    b"\xdf\xff\xff\xff\xff",  # map 32
    b"\xdb\xff\xff\xff\xff",  # str 32
    b"\xc6\xff\xff\xff\xff",  # bin 32
    b"\xc9\xff\xff\xff\xff\x01",  # ext 32
    b"\xd9\xff",  # str 8
]


@pytest.mark.timeout(60)
def test_huge_declared_lengths() -> None:
    for header in HUGE_HEADERS:
        assert outcome(header + b"\x00" * 16) == "error"
        # as the body, and as one field of a body
        assert outcome(b"\x96\x01\x01\x01\x02\x03" + header + b"\x00" * 16) == "error"
        assert outcome(b"\x96\x01\x01\x01\x02\x03\x93\xcb" + b"\x00" * 8 + header) == "error"


@pytest.mark.timeout(60)
def test_depth_bombs() -> None:
    for opener in (b"\x91", b"\x81\xa1k", b"\xdc\x00\x01"):
        assert outcome(opener * 100_000 + b"\xc0") == "error"
        assert outcome(b"\x96\x01\x01\x01\x02\x03" + opener * 50_000 + b"\xc0") == "error"


def test_ext_types_are_rejected_even_where_ignored() -> None:
    ts = msgpack.packb(msgpack.Timestamp(1, 0))
    for ext in (msgpack.packb(msgpack.ExtType(3, b"abcd")), ts):
        assert outcome(b"\x97" + FRAMES[0][1:] + ext) == "error"  # a 7th envelope slot


def test_trailing_bytes_are_rejected() -> None:
    for data in FRAMES:
        with pytest.raises(p.ProtocolError) as info:
            p.decode(data + b"\xc0")
        assert info.value.field == "frame"


def test_unpack_errors_are_wrapped() -> None:
    with pytest.raises(p.ProtocolError) as info:
        p.decode(b"\xc1")  # the one byte msgpack never uses
    assert info.value.__cause__ is not None


def test_oversize_frame() -> None:
    body = [4, b"\x00" * (p.MAX_FRAME_BYTES + 1), b"\x02", b""]
    with pytest.raises(p.ProtocolError, match="frame"):
        p.decode(frame(71, body))


@pytest.mark.parametrize("data", ["text", None, 3, [1, 2], memoryview(b"\xc1")])
def test_not_bytes(data: object) -> None:
    assert outcome(data) == "error"


def test_bytes_like_inputs_decode() -> None:
    assert outcome(bytearray(FRAMES[0])) == "ok"
    assert outcome(memoryview(FRAMES[0])) == "ok"


def nested(depth: int) -> bytes:
    return b"\x91" * depth + b"\xc0"


@pytest.mark.parametrize(
    ("extra", "valid"),
    [
        (msgpack.packb([0] * 64), True),
        (msgpack.packb([0] * 65), False),
        (msgpack.packb({str(i): 0 for i in range(64)}), True),
        (msgpack.packb({str(i): 0 for i in range(65)}), False),
        (msgpack.packb("x" * 4096), True),
        (msgpack.packb("x" * 4097), False),
        (msgpack.packb(b"x" * 4097), True),
        (msgpack.packb(msgpack.ExtType(1, b"z")), False),
        (nested(100), True),
        (nested(5000), False),
    ],
    ids=["array64", "array65", "map64", "map65", "str4096", "str4097", "bin", "ext", "deep100",
         "deep5000"],
)
def test_limits_hold_where_a_newer_minor_adds_fields(extra: bytes, valid: bool) -> None:
    # what a newer minor version may append is ignored, but read under the documented limits
    body = msgpack.packb([0.5, 1, 0])
    head = b"\x01\x01\x01\x02\x03"
    as_slot = b"\x97" + head + body + extra  # a 7th envelope slot
    as_field = b"\x96" + head + b"\x94" + body[1:] + extra  # a 4th body field
    for data in (as_slot, as_field):
        assert outcome(data) == ("ok" if valid else "error"), data[:16].hex()
