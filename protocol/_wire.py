"""Message bodies <-> msgpack: msgspec encoders and decoders, and the vector bins.

A body is the msgpack array of a message's fields in declared order (the messages are
array-like msgspec Structs). Scalars go as msgpack ints, floats (float64), bools, str and
nil; enums as their int code. Vectors go as `bin`:

- amplitudes and target: one tag byte, then little-endian data: tag 0 = float32 real parts
  (used when every imaginary part is 0 in float32), tag 1 = complex64 (re, im float32 pairs);
- robot_ids: one tag byte giving the width of an id, 2 (uint16, used when every id < 65536)
  or 4 (uint32), then the little-endian ids;
- covariance and gammas: little-endian float32, no tag;
- cells: the int8 occupancy bytes as they are.

A vector field's type (Amplitudes, RobotIds, Reals) names its layout, so one decoder hook
unpacks them all; its value is a numpy array whose dtype says the same (complex128, uint32,
float64), so one encoder hook packs them all.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import cache
from typing import Any

import msgspec
import numpy as np

from protocol.messages._base import field_error
from protocol.messages._fields import Amplitudes, Reals, RobotIds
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


_F32_HALF_TINY = 2.0**-150
"""Half float32's smallest subnormal: a float of at most this magnitude becomes 0 in float32."""


def amplitudes_to_bin(a: np.ndarray) -> bytes:
    """Tagged bytes of a complex128 amplitude vector: float32 real parts if every imaginary
    part is 0 in float32 (so that a decoded vector encodes to the same bytes), else complex64.
    """
    if len(a) <= _SMALL:
        v = a.view(_F8).tolist()  # re, im, re, im, ...
        imag = v[1::2]
        if any(imag) and max(map(abs, imag)) > _F32_HALF_TINY:
            return b"\x01" + _packer("f", len(v))(*v)
        return b"\x00" + _packer("f", len(a))(*v[0::2])
    if np.count_nonzero(a.imag.astype(_F4)):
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


_PACKS = ((_C16, amplitudes_to_bin), (_F8, _f32_to_bin), (_U4N, ids_to_bin))


def pack_vector(obj: Any) -> bytes:
    """msgspec's encoder hook: a message's vector as its bin (the dtype tells which)."""
    if type(obj) is np.ndarray:
        dt = obj.dtype  # a message's vectors have these very dtype objects: no hashing
        if dt is _C16:
            return amplitudes_to_bin(obj)
        if dt is _F8:
            return _f32_to_bin(obj)
        if dt is _U4N:
            return ids_to_bin(obj)
        for dtype, pack in _PACKS:  # an equal dtype that is another object
            if dt == dtype:
                return pack(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


# --- bins -> arrays ----------------------------------------------------------------------
# These raise ValueError or TypeError: msgspec turns that into a ValidationError at the
# field's path, which the codec names.

def _bin(b: object) -> bytes:
    if type(b) is not bytes:
        raise TypeError(f"expected bin, got {type(b).__name__}")
    return b


def _tagged(b: bytes, dtypes: dict[int, np.dtype], dtype: np.dtype) -> np.ndarray:
    if not b:
        raise ValueError("empty bin, expected a tag byte")
    dt = dtypes.get(b[0])
    if dt is None:
        raise ValueError(f"unknown tag {b[0]}; allowed: {sorted(dtypes)}")
    if (len(b) - 1) % dt.itemsize:
        raise ValueError(f"{len(b) - 1} data bytes, not a multiple of {dt.itemsize}")
    out = _frombuffer(b, dt, -1, 1).astype(dtype)  # owns its data: the message keeps it
    out.setflags(write=False)
    return out


def amplitudes_from_bin(b: object) -> np.ndarray:
    """The complex128 amplitudes of a tagged bin."""
    return _tagged(_bin(b), _AMP_DTYPES, _C16)


def ids_from_bin(b: object) -> np.ndarray:
    """The uint32 ids of a tagged bin."""
    return _tagged(_bin(b), _ID_DTYPES, _U4N)


def reals_from_bin(b: object) -> np.ndarray:
    """The float64 values of a float32 bin."""
    if len(_bin(b)) % 4:
        raise ValueError(f"{len(b)} bytes, not a multiple of 4")  # type: ignore[arg-type]
    out = _frombuffer(b, _F4).astype(_F8)
    out.setflags(write=False)
    return out


_UNPACK_BY_TYPE: dict[type, Callable[[object], np.ndarray]] = {
    Amplitudes: amplitudes_from_bin,
    RobotIds: ids_from_bin,
    Reals: reals_from_bin,
}


def unpack_vector(kind: type, b: object) -> np.ndarray:
    """msgspec's decoder hook: a vector field's bin as its array (the field's type tells
    the layout)."""
    unpack = _UNPACK_BY_TYPE.get(kind)
    if unpack is None:
        raise NotImplementedError(kind)
    return unpack(b)


# --- decoders ----------------------------------------------------------------------------

DECODERS: dict[int, Callable[[Any], Message]] = {
    kind: msgspec.msgpack.Decoder(cls, dec_hook=unpack_vector).decode
    for kind, cls in MESSAGE_CLASSES.items()
}
"""Kind code -> body decoder: msgpack of at most the known fields -> validated message."""
FIELD_COUNTS: dict[int, int] = {
    kind: len(cls.__struct_fields__) for kind, cls in MESSAGE_CLASSES.items()
}
"""Kind code -> number of fields this version knows (more on the wire are ignored)."""

_encode_plain = msgspec.msgpack.Encoder().encode


def decode_values(kind: int, body: tuple) -> Message:
    """The message of kind `kind` from the plain msgpack values of its body (at most its
    known fields): they are packed again and read by the kind's own decoder, so that both
    paths of the codec judge a body alike. Raises ProtocolError("<Class>.<field>", ...)."""
    try:
        return DECODERS[kind](_encode_plain(body))
    except msgspec.ValidationError as err:
        raise field_error(MESSAGE_CLASSES[kind], err, body) from None
