"""Message bodies <-> msgpack: msgspec encoders and decoders, and the vector bins.

A body is the msgpack array of a message's fields in declared order (the messages are
array-like msgspec Structs). Scalars go as msgpack ints, floats (float64), bools, str and
nil; enums as their int code. Vectors go as `bin`:

- amplitudes and target: one tag byte, then little-endian data: tag 0 = float32 real parts
  (used when every imaginary part is exactly 0), tag 1 = complex64 (re, im float32 pairs);
- robot_ids: one tag byte giving the width of an id, 2 (uint16, used when every id < 65536)
  or 4 (uint32), then the little-endian ids;
- covariance and gammas: little-endian float32, no tag;
- cells: the int8 occupancy bytes as they are.

A message's vectors are numpy arrays whose dtype says their layout (complex128 amplitudes,
uint32 ids, float64 reals), so one encoder hook packs them all. A class with vectors is
decoded through a twin Struct that has `bytes` where the class has an array (same names,
same constraints), whose bins are then unpacked here.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import cache
from typing import Annotated, Any, NamedTuple, get_args, get_origin, get_type_hints

import msgspec
import numpy as np

from protocol.errors import ProtocolError
from protocol.messages._base import build, field_error
from protocol.registry import MESSAGE_CLASSES, Message

AMP_REAL = 0
"""Amplitude tag: float32 real parts follow."""
AMP_COMPLEX = 1
"""Amplitude tag: complex64 values follow."""

_F4 = np.dtype("<f4")
_F8 = np.dtype(np.float64)
_C8 = np.dtype("<c8")
_C16 = np.dtype(np.complex128)
_U2 = np.dtype("<u2")
_U4 = np.dtype("<u4")
_U4N = np.dtype(np.uint32)
_frombuffer = np.frombuffer
_AMP_DTYPES = {AMP_REAL: _F4, AMP_COMPLEX: _C8}
_ID_DTYPES = {2: _U2, 4: _U4}


# --- arrays -> bins ----------------------------------------------------------------------

_SMALL = 64
"""Vectors up to this length are packed with `struct` from a list: numpy's fixed cost of
about a microsecond a call is more than the work on a few values."""


@cache
def _packer(code: str, n: int) -> Callable[..., bytes]:
    return struct.Struct(f"<{n}{code}").pack


def amplitudes_to_bin(a: np.ndarray) -> bytes:
    """Tagged bytes of a complex128 amplitude vector: float32 if it is real, else complex64."""
    if len(a) <= _SMALL:
        v = a.view(_F8).tolist()  # re, im, re, im, ...
        if any(v[1::2]):
            return b"\x01" + _packer("f", len(v))(*v)
        return b"\x00" + _packer("f", len(a))(*v[0::2])
    if np.count_nonzero(a.imag):
        return b"\x01" + a.astype(_C8).tobytes()
    return b"\x00" + a.real.astype(_F4).tobytes()


def ids_to_bin(ids: np.ndarray) -> bytes:
    """Tagged bytes of a uint32 id vector: uint16 if every id fits, else uint32."""
    if len(ids) <= _SMALL:
        v = ids.tolist()
        if not v or max(v) < 65536:
            return b"\x02" + _packer("H", len(v))(*v)
        return b"\x04" + _packer("I", len(v))(*v)
    if int(ids.max()) < 65536:
        return b"\x02" + ids.astype(_U2).tobytes()
    return b"\x04" + ids.astype(_U4).tobytes()


def _f32_to_bin(a: np.ndarray) -> bytes:
    return a.astype(_F4).tobytes()


_PACK_BY_DTYPE: dict[np.dtype, Callable[[np.ndarray], bytes]] = {
    _C16: amplitudes_to_bin,
    _U4N: ids_to_bin,
    _F8: _f32_to_bin,
}


def pack_vector(obj: Any) -> bytes:
    """msgspec's encoder hook: a message's vector as its bin (the dtype tells which)."""
    if type(obj) is np.ndarray:
        pack = _PACK_BY_DTYPE.get(obj.dtype)
        if pack is not None:
            return pack(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


# --- bins -> arrays ----------------------------------------------------------------------

def _tagged(field: str, b: bytes, dtypes: dict[int, np.dtype], dtype: np.dtype) -> np.ndarray:
    if not b:
        raise ProtocolError(field, "empty bin, expected a tag byte")
    dt = dtypes.get(b[0])
    if dt is None:
        raise ProtocolError(field, f"unknown tag {b[0]}; allowed: {sorted(dtypes)}")
    if (len(b) - 1) % dt.itemsize:
        raise ProtocolError(field, f"{len(b) - 1} data bytes, not a multiple of {dt.itemsize}")
    out = _frombuffer(b, dt, -1, 1).astype(dtype)  # owns its data: the message keeps it
    out.setflags(write=False)
    return out


def amplitudes_from_bin(field: str, b: bytes) -> np.ndarray:
    """The complex128 amplitudes of a tagged bin; ProtocolError(field, ...) if malformed."""
    return _tagged(field, b, _AMP_DTYPES, _C16)


def ids_from_bin(field: str, b: bytes) -> np.ndarray:
    """The uint32 ids of a tagged bin; ProtocolError(field, ...) if malformed."""
    return _tagged(field, b, _ID_DTYPES, _U4N)


def reals_from_bin(field: str, b: bytes | None) -> np.ndarray | None:
    """The float64 values of a float32 bin (None stays None)."""
    if b is None:
        return None
    if len(b) % 4:
        raise ProtocolError(field, f"{len(b)} bytes, not a multiple of 4")
    out = _frombuffer(b, _F4).astype(_F8)
    out.setflags(write=False)
    return out


_UNPACK_BY_FIELD: dict[str, Callable[[str, Any], Any]] = {
    "amplitudes": amplitudes_from_bin,
    "target": amplitudes_from_bin,
    "robot_ids": ids_from_bin,
    "gammas": reals_from_bin,
    "covariance": reals_from_bin,
}


# --- per-class body decoders -------------------------------------------------------------

BodyDecoder = Callable[[Any], Message]
"""msgpack bytes (or msgspec.Raw) of a body -> the validated message."""


class BodyCodec(NamedTuple):
    """How the codec reads the body of one kind."""

    decode: BodyDecoder
    straight: bool
    """True if msgspec decodes the class itself (at most one vector), with `hook`."""
    hook: Callable[[type, Any], Any] | None


def _bare(hint: Any) -> Any:
    return get_args(hint)[0] if get_origin(hint) is Annotated else hint


def _is_vector(hint: Any) -> bool:
    bare = _bare(hint)
    return bare is np.ndarray or np.ndarray in get_args(bare)


def _wire_twin(cls: Any) -> type:
    """The Struct that decodes `cls`'s body: `bytes` (or `bytes | None`) for every vector."""
    hints = get_type_hints(cls, include_extras=True)
    names = cls.__struct_fields__
    defaults = dict(zip(names[len(names) - len(cls.__struct_defaults__):],
                        cls.__struct_defaults__, strict=True))
    fields: list[tuple] = []
    for name in names:
        hint = hints[name]
        if _is_vector(hint):
            hint = bytes | None if type(None) in get_args(_bare(hint)) else bytes
        fields.append((name, hint, defaults[name]) if name in defaults else (name, hint))
    return msgspec.defstruct(
        f"{cls.__name__}Body", fields, array_like=True, frozen=True,
        forbid_unknown_fields=True, gc=False,
    )


def _compile(cls: Any) -> BodyCodec:
    """The body codec of `cls`: msgspec straight into the class when it has at most one
    vector (a decoder hook turns that field's bin into its array), else through the class's
    twin with `bytes` fields."""
    hints = get_type_hints(cls)
    vectors = [
        (i, f"{cls.__name__}.{name}", _UNPACK_BY_FIELD[name])
        for i, name in enumerate(cls.__struct_fields__)
        if _is_vector(hints[name])
    ]
    if len(vectors) <= 1:
        hook = None
        if vectors:
            _, field, unpack_bin = vectors[0]

            def hook(kind: type, b: Any) -> Any:
                if kind is np.ndarray and type(b) is bytes:
                    return unpack_bin(field, b)
                raise ProtocolError(field, f"expected bin, got {type(b).__name__}")

        decoder = msgspec.msgpack.Decoder(cls, dec_hook=hook)
        return BodyCodec(decoder.decode, True, hook)

    twin = _wire_twin(cls)
    twin_decoder = msgspec.msgpack.Decoder(twin)
    astuple = msgspec.structs.astuple

    def unpack(wire: Any) -> Message:
        values = list(astuple(wire))
        for i, field, unpack_bin in vectors:
            values[i] = unpack_bin(field, values[i])
        return build(cls, tuple(values))

    def decode(data: Any) -> Message:
        return unpack(twin_decoder.decode(data))

    return BodyCodec(decode, False, None)


BODY_CODECS: dict[int, BodyCodec] = {kind: _compile(cls) for kind, cls in MESSAGE_CLASSES.items()}
"""Kind code -> how to read its body."""
DECODERS: dict[int, BodyDecoder] = {kind: c.decode for kind, c in BODY_CODECS.items()}
"""Kind code -> body decoder: msgpack of at most the known fields -> validated message."""
_encode_plain = msgspec.msgpack.Encoder().encode


def decode_values(kind: int, body: tuple) -> Message:
    """The message of kind `kind` from the plain msgpack values of its body (at most its
    known fields): they are packed again and read by the kind's own decoder, so that both
    paths of the codec judge a body alike. Raises ProtocolError("<Class>.<field>", ...)."""
    cls = MESSAGE_CLASSES[kind]
    try:
        return DECODERS[kind](_encode_plain(body))
    except msgspec.ValidationError as err:
        raise field_error(cls, err, body) from None
FIELD_COUNTS: dict[int, int] = {
    kind: len(cls.__struct_fields__) for kind, cls in MESSAGE_CLASSES.items()
}
"""Kind code -> number of fields this version knows (more on the wire are ignored)."""
