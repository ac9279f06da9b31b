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

from collections.abc import Callable
from math import hypot
from typing import Any

import msgspec
import numpy as np

from protocol.messages import (
    AMP_COMPLEX,
    AMP_REAL,
    C16,
    F4_BYTES,
    F8,
    F8_BYTES,
    F8_OF,
    NORM_TOLERANCE,
    REAL_C16_BYTES,
    SHORT,
    TAGGED_U2_BYTES,
    U4,
    U4_BYTES,
    U4_OF,
    Amplitudes,
    Reals,
    RobotIds,
    WireBacked,
    amplitudes_bin,
    check_norm,
    field_error,
    frozen,
    kept_bin,
    struct_table,
)
from protocol.registry import MESSAGE_CLASSES, Message

_F4 = np.dtype("<f4")
_C8 = np.dtype("<c8")
_U2 = np.dtype("<u2")
_frombuffer = np.frombuffer


_F4_AT_1 = [s.unpack_from for s in struct_table("<{}f")]  # the values after a tag byte
_F4_OF = [s.unpack for s in struct_table("<{}f")]
_U2_AT_1 = [s.unpack_from for s in struct_table("<{}H")]


# --- arrays -> bins ----------------------------------------------------------------------
# Vectors of at most SHORT values are read with one `tobytes` and written with one struct
# call: numpy's fixed cost of 0.1-0.3 us a call is more than the work on a few values.

def amplitudes_to_bin(a: np.ndarray) -> bytes:
    """Tagged bytes of a complex128 amplitude vector: float32 real parts if every imaginary
    part is 0 in float32 (so that a decoded vector encodes to the same bytes), else complex64.
    """
    k = a.shape[0]
    if k <= SHORT:
        return amplitudes_bin(F8_OF[2 * k](a.tobytes()))  # re, im, re, im, ...
    if np.count_nonzero(a.imag.astype(_F4)):
        return b"\x01" + a.astype(_C8).tobytes()
    return b"\x00" + a.real.astype(_F4).tobytes()


def ids_to_bin(ids: np.ndarray) -> bytes:
    """Tagged bytes of a uint32 id vector: uint16 if every id fits, else uint32."""
    k = ids.shape[0]
    if k <= SHORT:
        data = ids.tobytes()
        v = U4_OF[k](data)
        if not v or max(v) < 65536:
            return TAGGED_U2_BYTES[k](2, *v)
        return b"\x04" + data
    if int(ids.max()) < 65536:
        return b"\x02" + ids.astype(_U2).tobytes()
    return b"\x04" + ids.astype(U4, copy=False).tobytes()


def _f32_to_bin(a: np.ndarray) -> bytes | memoryview:
    k = a.shape[0]
    if k <= SHORT:
        return F4_BYTES[k](*a.tolist())
    return a.astype(_F4).data  # type: ignore[return-value]  # msgspec packs it as bin


_PACKS = ((C16, amplitudes_to_bin), (F8, _f32_to_bin), (U4, ids_to_bin))


def pack_vector(obj: Any) -> bytes | memoryview:
    """msgspec's encoder hook: a message's vector as its bin (the dtype tells which).

    A short vector built in code keeps its bin behind the array (`_vectors.WireBacked`);
    the sizes a bin of the array's length can have guard against an array taken by hand
    over part of such a buffer."""
    if type(obj) is np.ndarray:
        dt = obj.dtype  # a message's vectors have these very dtype objects: no hashing
        w = obj.base
        if type(w) is WireBacked:
            n = obj.nbytes
            if dt is C16:  # n = 16 k; tag + 4 k (real) or tag + 8 k (complex)
                kept = kept_bin(w, n, (1 + (n >> 2), 1 + (n >> 1)))
            elif dt is U4:  # n = 4 k; tag + 2 k or tag + 4 k
                kept = kept_bin(w, n, (1 + (n >> 1), 1 + n))
            else:  # F8: n = 8 k; 4 k
                kept = kept_bin(w, n, (n >> 1,))
            if kept is not None:
                return kept
        if dt is C16:
            return amplitudes_to_bin(obj)
        if dt is F8:
            return _f32_to_bin(obj)
        if dt is U4:
            return ids_to_bin(obj)
        for dtype, pack in _PACKS:  # an equal dtype that is another object
            if dt == dtype:
                return pack(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


# --- bins -> arrays ----------------------------------------------------------------------
# These raise ValueError or TypeError: msgspec turns that into a ValidationError at the
# field's path, which the codec names. Short vectors become one np.frombuffer over bytes
# that struct wrote (read-only, and kept by the message as it is); long ones one numpy cast.

def _bin(b: object) -> bytes:
    if type(b) is not bytes:
        raise TypeError(f"expected bin, got {type(b).__name__}")
    return b


def _count(n: int, itemsize: int) -> int:
    if n % itemsize:
        raise ValueError(f"{n} data bytes, not a multiple of {itemsize}")
    return n // itemsize


def amplitudes_from_bin(b: object) -> np.ndarray:
    """The complex128 amplitudes of a tagged bin; their norm is checked too."""
    n = len(_bin(b)) - 1
    if n < 0:
        raise ValueError("empty bin, expected a tag byte")
    tag = b[0]  # type: ignore[index]
    if tag == AMP_REAL:
        k = _count(n, 4)
        if k <= SHORT:
            v = _F4_AT_1[k](b, 1)
            check_norm(v)
            return _frombuffer(REAL_C16_BYTES[k](*v), C16)
        a = _frombuffer(b, _F4, -1, 1).astype(C16)  # type: ignore[call-overload]
    elif tag == AMP_COMPLEX:
        k = _count(n, 8)
        if k <= SHORT:
            v = _F4_AT_1[2 * k](b, 1)
            check_norm(v)
            return _frombuffer(F8_BYTES[2 * k](*v), C16)
        a = _frombuffer(b, _C8, -1, 1).astype(C16)  # type: ignore[call-overload]
    else:
        raise ValueError(f"unknown tag {tag}; allowed: {[AMP_REAL, AMP_COMPLEX]}")
    check_norm(a.view(F8).tolist())
    return frozen(a)


def ids_from_bin(b: object) -> np.ndarray:
    """The uint32 ids of a tagged bin."""
    n = len(_bin(b)) - 1
    if n < 0:
        raise ValueError("empty bin, expected a tag byte")
    tag = b[0]  # type: ignore[index]
    if tag == 2:
        k = _count(n, 2)
        if k <= SHORT:
            return _frombuffer(U4_BYTES[k](*_U2_AT_1[k](b, 1)), U4)
        return frozen(_frombuffer(b, _U2, -1, 1).astype(U4))  # type: ignore[call-overload]
    if tag == 4:
        _count(n, 4)
        return _frombuffer(b[1:], U4)  # type: ignore[index]  # an aligned copy of the ids
    raise ValueError(f"unknown tag {tag}; allowed: [2, 4]")


def reals_from_bin(b: object) -> np.ndarray:
    """The float64 values of a float32 bin."""
    k = _count(len(_bin(b)), 4)
    if k <= SHORT:
        return _frombuffer(F8_BYTES[k](*_F4_OF[k](b)), F8)
    return frozen(_frombuffer(b, _F4).astype(F8))  # type: ignore[call-overload]


_AMP_SHORT = 4 * SHORT  # data bytes of the longest short real amplitude vector
_LO, _HI = 1.0 - NORM_TOLERANCE, 1.0 + NORM_TOLERANCE


def unpack_vector(kind: type, b: object) -> np.ndarray:
    """msgspec's decoder hook: a vector field's bin as its array (the field's type tells
    the layout).

    A valid short vector is read here in a few C calls; anything else, including every
    invalid bin, goes to the full function of its type, which names what is wrong.
    """
    if type(b) is bytes:
        if kind is Amplitudes:
            n = len(b) - 1
            if 0 < n <= _AMP_SHORT and not n & 3:
                tag = b[0]
                if tag == AMP_REAL:
                    v = _F4_AT_1[n >> 2](b, 1)
                    if _LO <= hypot(*v) <= _HI:
                        return _frombuffer(REAL_C16_BYTES[n >> 2](*v), C16)
                elif tag == AMP_COMPLEX and not n & 7:
                    v = _F4_AT_1[n >> 2](b, 1)
                    if _LO <= hypot(*v) <= _HI:
                        return _frombuffer(F8_BYTES[n >> 2](*v), C16)
            return amplitudes_from_bin(b)
        if kind is Reals:
            n = len(b)
            if n <= 4 * SHORT and not n & 3:
                return _frombuffer(F8_BYTES[n >> 2](*_F4_OF[n >> 2](b)), F8)
            return reals_from_bin(b)
        if kind is RobotIds:
            n = len(b) - 1
            if 0 <= n <= 2 * SHORT and not n & 1 and b[0] == 2:
                return _frombuffer(U4_BYTES[n >> 1](*_U2_AT_1[n >> 1](b, 1)), U4)
            return ids_from_bin(b)
    unpack = _FROM_BIN.get(kind)  # not bytes: the full function names what is wrong
    if unpack is None:
        raise NotImplementedError(kind)
    return unpack(b)


_FROM_BIN: dict[type, Callable[[object], np.ndarray]] = {
    Amplitudes: amplitudes_from_bin,
    RobotIds: ids_from_bin,
    Reals: reals_from_bin,
}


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
