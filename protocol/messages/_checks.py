"""The checks no field constraint can say, one function each.

A message's `__post_init__` calls these after msgspec has checked every field's type and
range: UTF-8 length of text, float vectors (dtype, shape, a read-only copy), values in
[0, 1]. Each raises ProtocolError("<Class>.<field>", reason) and nothing else. (Amplitudes
and robot ids are checked where they become arrays, in `_vectors`: unit norm, id range.)
"""

from __future__ import annotations

import numpy as np
from msgspec.structs import force_setattr

from protocol.errors import ProtocolError
from protocol.messages._fields import MAX_TEXT_BYTES
from protocol.messages._vectors import fractions_ok, is_kept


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


def vector(obj: object, name: str, dtype: np.dtype, *, length: int | None = None) -> np.ndarray:
    """Store `obj.name` as a read-only 1-D array of `dtype` (a copy, unless it is already an
    owned read-only one) and check its length; returns it.

    Accepts anything numpy turns into a 1-D numeric array (complex only for a complex dtype).
    """
    v = getattr(obj, name)
    if not is_kept(v, dtype):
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


def fractions(obj: object, name: str, a: np.ndarray) -> None:
    """Check that every value of the float vector `a` is in [0, 1] (NaN is not)."""
    if not fractions_ok(a):
        raise fail(obj, name, "each value must be in [0, 1]")
