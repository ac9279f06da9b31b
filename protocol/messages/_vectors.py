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


def is_kept(v: object, dtype: np.dtype) -> bool:
    """True for a 1-D read-only array of `dtype` that no one can change through another
    name: a view of immutable bytes (what this module makes), or one owning its data."""
    if type(v) is not np.ndarray or v.dtype is not dtype or v.ndim != 1:
        return False
    base = v.base
    return type(base) is bytes or (base is None and not v.flags.writeable)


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
    if is_kept(v, C16):
        a = v
    else:
        raw = v if type(v) is np.ndarray else np.asarray(v)
        if raw.ndim != 1 or raw.dtype.kind not in "iufc":
            raise TypeError(f"expected a 1-D real or complex vector, got dtype {raw.dtype} "
                            f"ndim {raw.ndim}")
        k = raw.shape[0]
        if k > SHORT:
            a = frozen(raw.astype(C16))
            _check_norm_array(a)
            return a
        if raw.dtype.kind == "c":
            data = raw.astype(C16, copy=False).tobytes()
            check_norm(F8_OF[2 * k](data))
        else:
            values = raw.tolist()
            check_norm(values)
            data = REAL_C16_BYTES[k](*values)
        return _frombuffer(data, C16)
    k = a.shape[0]
    if k > SHORT:
        _check_norm_array(a)
    else:
        check_norm(F8_OF[2 * k](a.tobytes()))
    return a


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
        try:
            return _frombuffer(U4_BYTES[k](*raw.tolist()), U4)
        except struct.error:
            raise ValueError(out_of_range) from None
    fits = raw.dtype.kind == "u" and raw.dtype.itemsize <= 4
    if not fits and (int(raw.min()) < 0 or int(raw.max()) > U32_MAX):
        raise ValueError(out_of_range)
    return frozen(raw.astype(U4))


def fractions_ok(a: np.ndarray) -> bool:
    """True if every value of the float vector `a` is in [0, 1] (NaN is not)."""
    if a.shape[0] <= SHORT:
        v = a.tolist()
        if not v:
            return True
        s = sum(v)  # NaN if any value is (min and max skip a NaN that is not first)
        return min(v) >= 0.0 and max(v) <= 1.0 and s == s
    return bool(a.min() >= 0.0 and a.max() <= 1.0)  # also false for NaN
