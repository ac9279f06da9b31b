"""The constrained field types of the messages, declared once and validated by msgspec in C.

A message field is `Annotated[<one of these>, Meta(description=...)]`: the type carries the
range (or, for a vector, the wire layout), the field its own unit and meaning. msgspec checks
the range when it decodes a frame and when a message is built in code
(`protocol.messages._base`).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Annotated

import numpy as np
from msgspec import Meta

U32_MAX = 2**32 - 1
"""Largest robot id, sequence number or counter: every integer field is 0 <= v <= U32_MAX."""
MAX_TEXT_BYTES = 64
"""Longest `text` field, in bytes of UTF-8."""
F64_MAX = sys.float_info.max
"""Largest finite float: a bound of +-F64_MAX means "finite" (NaN fails every bound)."""

U32 = Annotated[int, Meta(ge=0, le=U32_MAX)]
"""An id, counter or code, 0..2**32-1."""
Level = Annotated[int, Meta(ge=0, le=3)]
"""A severity: 0 info, 1 warning, 2 error, 3 critical."""
Finite = Annotated[float, Meta(ge=-F64_MAX, le=F64_MAX)]
"""Any finite float (an int is accepted and becomes a float)."""
NonNegative = Annotated[float, Meta(ge=0.0, le=F64_MAX)]
"""A finite float >= 0."""
Positive = Annotated[float, Meta(gt=0.0, le=F64_MAX)]
"""A finite float > 0."""
Fraction = Annotated[float, Meta(ge=0.0, le=1.0)]
"""A float in [0, 1]."""
Text = Annotated[str, Meta(max_length=MAX_TEXT_BYTES)]
"""Human-readable text; at most MAX_TEXT_BYTES bytes of UTF-8 (the byte count is checked by
`_checks.text`, since a length constraint counts characters)."""


class _VectorType(type):
    """The type of a vector field: it names the field's wire layout, and its instances are
    numpy arrays.

    msgspec checks that what a decoder hook returns is an instance of the field's type. A
    class with this metaclass is not a plain `type`, so msgspec reads its `__origin__`, as
    for a generic alias, and checks against np.ndarray in C (an `__instancecheck__` of ours
    would cost a Python call, about 0.15 us, per vector decoded)."""

    __origin__ = np.ndarray

    def __instancecheck__(cls, obj: object) -> bool:
        return type(obj) is np.ndarray


if TYPE_CHECKING:
    Amplitudes = RobotIds = Reals = np.ndarray
else:

    class Amplitudes(metaclass=_VectorType):
        """A read-only complex128 vector of amplitudes; on the wire a tagged bin (tag 0:
        float32 real parts, tag 1: complex64)."""

    class RobotIds(metaclass=_VectorType):
        """A read-only uint32 vector of robot ids; on the wire a tagged bin (tag 2: uint16,
        tag 4: uint32)."""

    class Reals(metaclass=_VectorType):
        """A read-only float64 vector; on the wire a bin of float32."""


VECTOR_TYPES: tuple[type, ...] = (Amplitudes, RobotIds, Reals)
"""The vector field types: the value is a numpy array, the type names its wire layout."""


def is_vector_type(hint: object) -> bool:
    """True if `hint` (a field annotation, Annotated or not) is one of the VECTOR_TYPES."""
    return isinstance(hint, _VectorType)
