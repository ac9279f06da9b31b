"""A message's vectors as read-only numpy arrays, made with as few numpy calls as possible.

numpy costs 0.1-0.3 us a call whatever the size, more than the work on the few values of a
state (4 or 8 amplitudes) or a one-robot update. So a short vector's values go through
`struct` (one C call to read or write them all), and its array is one `np.frombuffer` over
an immutable `bytes` object: read-only, and no one can make it writable again, so a message
keeps such an array without a copy. Long vectors use numpy alone.

The functions here raise ValueError or TypeError with the reason; msgspec turns that into a
ValidationError at the field's path, which the protocol names (`_base.field_error`).
"""

from __future__ import annotations

import math
import struct

import numpy as np

from protocol.messages._fields import U32_MAX

SHORT = 64
"""Vectors of at most this many values take the `struct` path."""
NORM_TOLERANCE = 1e-3
"""Largest accepted | ||psi|| - 1 | of an amplitude vector."""

C16 = np.dtype(np.complex128)
F8 = np.dtype(np.float64)
U4 = np.dtype(np.uint32)
U8 = np.dtype(np.uint64)
_ONE_BITS = 0x3FF0000000000000  # the bits of 1.0; -0.0, negatives and NaN have more
_LO = 1.0 - NORM_TOLERANCE
_HI = 1.0 + NORM_TOLERANCE
_frombuffer = np.frombuffer


def struct_table(fmt: str, n: int = 2 * SHORT) -> list[struct.Struct]:
    """struct.Struct(fmt.format(k)) for k = 0..n, indexed by k."""
    return [struct.Struct(fmt.format(k)) for k in range(n + 1)]


F8_OF = [s.unpack for s in struct_table("<{}d")]
"""F8_OF[k](b): the k float64 values of b."""
F8_BYTES = [s.pack for s in struct_table("<{}d")]
"""F8_BYTES[k](*v): k floats as float64 bytes."""
REAL_C16_BYTES = [struct.Struct("<" + "d8x" * k).pack for k in range(SHORT + 1)]
"""REAL_C16_BYTES[k](*re): k real floats as complex128 bytes (each imaginary part 0)."""
U4_OF = [s.unpack for s in struct_table("<{}I")]
"""U4_OF[k](b): the k uint32 values of b."""
U4_BYTES = [s.pack for s in struct_table("<{}I")]
"""U4_BYTES[k](*v): k ints as uint32 bytes (struct.error outside 0..2**32-1)."""
U8_OF = [s.unpack for s in struct_table("<{}Q")]
"""U8_OF[k](b): the k uint64 values of b (the bits of k float64)."""


F4_BYTES = [s.pack for s in struct_table("<{}f")]
"""F4_BYTES[k](*v): k floats as float32 bytes (OverflowError beyond float32's range)."""
TAGGED_U2_BYTES = [s.pack for s in struct_table("<B{}H")]
"""TAGGED_U2_BYTES[k](tag, *v): a tag byte, then k ints as uint16."""
TAGGED_F4_BYTES = [s.pack for s in struct_table("<B{}f")]
"""TAGGED_F4_BYTES[k](tag, *v): a tag byte, then k floats as float32."""
AMP_REAL = 0
"""Amplitude bin tag: float32 real parts follow."""
AMP_COMPLEX = 1
"""Amplitude bin tag: complex64 values follow."""
_F32_HALF_TINY = 2.0**-150
"""Half float32's smallest subnormal: a float of at most this magnitude becomes 0 in float32."""


class WireBacked(bytes):
    """The immutable buffer of a short vector this module made: the array's data, then the
    vector's wire bin. The array is `np.frombuffer(buffer, dtype, length)`, so its `base`
    is the buffer, and the encoder takes the bin from it instead of packing again (the
    values were read once, to check them, and packed then)."""

    __slots__ = ()


def kept_bin(w: WireBacked, n: int, sizes: tuple[int, ...]) -> bytes | None:
    """The wire bin behind an array of `n` bytes over the buffer `w`, if the rest of `w`
    has one of the bin `sizes` that an array of that length has (so a shorter array taken
    over the same buffer by hand is packed afresh), else None."""
    rest = len(w) - n
    return w[n:] if rest in sizes else None


def amplitudes_bin(v: tuple | list) -> bytes:
    """The tagged bin of amplitudes given as (re, im, re, im, ...) floats: float32 real parts
    if every imaginary part is 0 in float32 (so that a decoded vector encodes to the same
    bytes), else complex64."""
    imag = v[1::2]
    if any(imag) and max(map(abs, imag)) > _F32_HALF_TINY:
        return TAGGED_F4_BYTES[len(v)](AMP_COMPLEX, *v)
    return TAGGED_F4_BYTES[len(imag)](AMP_REAL, *v[0::2])


def is_kept(v: object, dtype: np.dtype) -> bool:
    """True for a 1-D read-only array of `dtype` that no one can change through another
    name: a view of immutable bytes (what this module makes), or one owning its data."""
    if type(v) is not np.ndarray or v.dtype is not dtype or v.ndim != 1:
        return False
    base = v.base
    return type(base) in _IMMUTABLE or (base is None and not v.flags.writeable)


_IMMUTABLE = (bytes, WireBacked)


def frozen(a: np.ndarray) -> np.ndarray:
    """`a`, made read-only (for arrays of the long-vector path, which own their data)."""
    a.setflags(write=False)
    return a


def check_norm(values: tuple | list) -> None:
    """Check | ||psi|| - 1 | <= NORM_TOLERANCE, given psi's float components (re and im
    parts, or real parts alone); NaN or inf fails too."""
    n = math.hypot(*values)
    if not _LO <= n <= _HI:
        raise ValueError(f"norm {n:.6g}, expected 1 within {NORM_TOLERANCE}")


def _check_norm_array(a: np.ndarray) -> None:
    n = float(np.linalg.norm(a))
    if not _LO <= n <= _HI:
        raise ValueError(f"norm {n:.6g}, expected 1 within {NORM_TOLERANCE}")


def amplitudes(v: object) -> np.ndarray:
    """A unit-norm amplitude vector as a read-only complex128 array (a copy, unless `v`
    already is such an array). Accepts anything numpy turns into a 1-D numeric array."""
    raw = v if type(v) is np.ndarray else np.asarray(v)
    if raw.ndim != 1 or raw.dtype.kind not in "iufc":
        raise TypeError(f"expected a 1-D real or complex vector, got dtype {raw.dtype} "
                        f"ndim {raw.ndim}")
    k = raw.shape[0]
    if k > SHORT:
        a = raw if is_kept(raw, C16) else frozen(raw.astype(C16))
        _check_norm_array(a)
        return a
    if is_kept(raw, C16):  # checked again: it may be an array over bytes made elsewhere
        check_norm(F8_OF[2 * k](raw.tobytes()))
        return raw
    if raw.dtype.kind == "c":
        data = raw.astype(C16, copy=False).tobytes()
        values = F8_OF[2 * k](data)
        check_norm(values)
        wire = amplitudes_bin(values)
    else:
        values = raw.tolist()
        check_norm(values)
        data = REAL_C16_BYTES[k](*values)
        wire = TAGGED_F4_BYTES[k](AMP_REAL, *values)
    return _frombuffer(WireBacked(data + wire), C16, k)


def robot_ids(v: object) -> np.ndarray:
    """Robot ids 0..U32_MAX as a read-only uint32 array (a copy, unless `v` already is
    such an array). Accepts anything numpy turns into a 1-D integer array."""
    if is_kept(v, U4):
        return v  # type: ignore[return-value]
    try:
        raw = v if type(v) is np.ndarray else np.asarray(v)
    except (TypeError, ValueError) as err:
        raise TypeError(f"not an id vector ({err})") from err
    if raw.ndim != 1 or (raw.dtype.kind not in "iu" and raw.size):
        raise TypeError(f"expected a 1-D integer vector, got dtype {raw.dtype} ndim {raw.ndim}")
    k = raw.shape[0]
    out_of_range = f"ids must be in [0, {U32_MAX}]"
    if k <= SHORT:
        values = raw.tolist()
        try:
            data = U4_BYTES[k](*values)
        except struct.error:
            raise ValueError(out_of_range) from None
        wire = TAGGED_U2_BYTES[k](2, *values) if not k or max(values) < 65536 else b"\x04" + data
        return _frombuffer(WireBacked(data + wire), U4, k)
    fits = raw.dtype.kind == "u" and raw.dtype.itemsize <= 4
    if not fits and (int(raw.min()) < 0 or int(raw.max()) > U32_MAX):
        raise ValueError(out_of_range)
    return frozen(raw.astype(U4))


def reals(v: object) -> np.ndarray:
    """A short 1-D real vector as a read-only float64 array with its float32 bin; anything
    else as numpy makes it, for the message's own check (`_checks.vector`), which also
    reshapes a covariance and names what is wrong."""
    raw = v if type(v) is np.ndarray else np.asarray(v)
    if type(raw.base) is WireBacked and raw.dtype is F8:
        return raw
    if raw.ndim != 1 or raw.dtype.kind not in "iuf" or raw.shape[0] > SHORT:
        return raw
    values = raw.tolist()
    try:
        wire = F4_BYTES[len(values)](*values)
    except OverflowError:  # beyond float32: the message's check says so
        return raw
    return _frombuffer(WireBacked(F8_BYTES[len(values)](*values) + wire), F8, len(values))


def fractions_ok(a: np.ndarray) -> bool:
    """True if every value of the float vector `a` is in [0, 1] (NaN is not)."""
    k = a.shape[0]
    if k <= SHORT:
        if a.dtype is F8 and (not k or max(U8_OF[k](a.tobytes())) <= _ONE_BITS):
            return True  # the bits of a float in [+0, 1] are at most those of 1.0
        v = a.tolist()
        if not v:
            return True
        s = sum(v)  # NaN if any value is (min and max skip a NaN that is not first)
        return min(v) >= 0.0 and max(v) <= 1.0 and s == s
    if a.dtype is F8 and a.flags.c_contiguous and int(a.view(U8).max()) <= _ONE_BITS:
        return True  # one pass instead of min and max; -0.0, negatives and NaN have more bits
    return bool(a.min() >= 0.0 and a.max() <= 1.0)  # also false for NaN
