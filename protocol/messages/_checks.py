"""The checks no field constraint can say, one function each.

A message's `__post_init__` calls these after msgspec has checked every field's type and
range: UTF-8 length of text, vectors (dtype, shape, a read-only copy), robot ids, unit norm.
Each raises ProtocolError("<Class>.<field>", reason) and nothing else.
"""

from __future__ import annotations

import math

import numpy as np
from msgspec.structs import force_setattr

from protocol.errors import ProtocolError
from protocol.messages._fields import MAX_TEXT_BYTES, U32_MAX

NORM_TOLERANCE = 1e-3
"""Largest accepted | ||psi|| - 1 | of an amplitude vector."""
_F8 = np.dtype(np.float64)
_LO = 1.0 - NORM_TOLERANCE
_HI = 1.0 + NORM_TOLERANCE


def fail(obj: object, name: str, reason: str) -> ProtocolError:
    """The ProtocolError for field `name` of message `obj` (to be raised by the caller)."""
    return ProtocolError(f"{type(obj).__name__}.{name}", reason)


def text(obj: object, name: str, max_bytes: int = MAX_TEXT_BYTES) -> None:
    """Check that the str `obj.name` is at most `max_bytes` bytes of UTF-8."""
    t = getattr(obj, name)
    if t.isascii():  # one byte a character, and the length constraint already held
        return
    try:
        n = len(t.encode("utf-8"))
    except UnicodeEncodeError:
        raise fail(obj, name, "not encodable as UTF-8") from None
    if n > max_bytes:
        raise fail(obj, name, f"{n} bytes of UTF-8, at most {max_bytes}")


def _owned(v: object, dtype: np.dtype) -> bool:
    """True for a 1-D read-only array of `dtype` that owns its data (a message's own vector,
    or one the decoder made): it cannot change, so it is kept without a copy."""
    return (
        type(v) is np.ndarray
        and v.dtype is dtype
        and v.base is None
        and v.ndim == 1
        and not v.flags.writeable
    )


def vector(obj: object, name: str, dtype: np.dtype, *, length: int | None = None) -> np.ndarray:
    """Store `obj.name` as a read-only 1-D array of `dtype` (a copy, unless it is already an
    owned read-only one) and check its length; returns it.

    Accepts anything numpy turns into a 1-D numeric array (complex only for a complex dtype).
    """
    v = getattr(obj, name)
    if not _owned(v, dtype):
        try:
            raw = v if type(v) is np.ndarray else np.asarray(v)
            kind = raw.dtype.kind
            if raw.ndim != 1 or kind not in "iufc" or (kind == "c" and dtype.kind != "c"):
                want = "real or complex" if dtype.kind == "c" else "real"
                got = f"dtype {raw.dtype} ndim {raw.ndim}"
                raise fail(obj, name, f"expected a 1-D {want} vector, got {got}")
            v = raw.astype(dtype)
        except ProtocolError:
            raise
        except (TypeError, ValueError, OverflowError) as err:
            raise fail(obj, name, f"not a numeric vector ({err})") from err
        v.setflags(write=False)
        force_setattr(obj, name, v)
    if length is not None and len(v) != length:
        raise fail(obj, name, f"length {len(v)}, expected {length}")
    return v


def ids(obj: object, name: str, max_len: int) -> np.ndarray:
    """Store `obj.name` as a read-only uint32 vector of robot ids 0..U32_MAX; returns it."""
    v = getattr(obj, name)
    u4 = np.dtype(np.uint32)
    if _owned(v, u4):
        a = v
    else:
        try:
            raw = v if type(v) is np.ndarray else np.asarray(v)
        except (TypeError, ValueError) as err:
            raise fail(obj, name, f"not an id vector ({err})") from err
        if raw.ndim != 1 or (raw.dtype.kind not in "iu" and raw.size):
            got = f"dtype {raw.dtype} ndim {raw.ndim}"
            raise fail(obj, name, f"expected a 1-D integer vector, got {got}")
        fits = raw.dtype.kind == "u" and raw.dtype.itemsize <= 4
        if raw.size and not fits:
            if raw.size <= 64:  # Python's min and max cost less than two numpy reductions
                values = raw.tolist()
                lo, hi = min(values), max(values)
            else:
                lo, hi = int(raw.min()), int(raw.max())
            if lo < 0 or hi > U32_MAX:
                raise fail(obj, name, f"ids must be in [0, {U32_MAX}]")
        a = raw.astype(u4)
        a.setflags(write=False)
        force_setattr(obj, name, a)
    if a.shape[0] > max_len:
        raise fail(obj, name, f"{a.shape[0]} ids, at most {max_len}")
    return a


def unit_norm(obj: object, name: str, a: np.ndarray) -> None:
    """Check | ||a|| - 1 | <= NORM_TOLERANCE of a complex vector; NaN or inf fails too."""
    n = math.hypot(*a.view(_F8).tolist())  # for 4-8 amplitudes, faster than a numpy norm
    if not _LO <= n <= _HI:
        raise fail(obj, name, f"norm {n:.6g}, expected 1 within {NORM_TOLERANCE}")


def fractions(obj: object, name: str, a: np.ndarray) -> None:
    """Check that every value of the float vector `a` is in [0, 1] (NaN is not)."""
    if len(a) <= 32:
        ok = all(0.0 <= x <= 1.0 for x in a.tolist())
    else:
        ok = bool(a.min() >= 0.0 and a.max() <= 1.0)  # also false for NaN
    if not ok:
        raise fail(obj, name, "each value must be in [0, 1]")
