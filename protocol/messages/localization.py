"""Localization and mapping messages (family LOCALIZATION): kinds 10-12."""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import numpy as np
from msgspec import Meta
from msgspec.structs import force_setattr

from protocol.enums import Family
from protocol.messages._base import Message
from protocol.messages._checks import fail, vector
from protocol.messages._fields import U32, Finite, Fraction, Positive, Reals

__all__ = ["MAX_MAP_CELLS", "LandmarkDetected", "MapFragment", "PositionUpdate"]

MAX_MAP_CELLS = 131_072
"""Most cells in one MapFragment (width * height), e.g. 362 x 362."""

_F32_MAX = float(np.finfo(np.float32).max)
_F8 = np.dtype(np.float64)
_OCCUPANCY = bytes([*range(101), 0xFF])  # the valid int8 cells: 0..100 and -1


class PositionUpdate(Message, eq=False):
    """A robot's pose estimate, published on a timer.

    covariance: None, or the 3x3 covariance of (x, y, heading) in row-major order as 9
    values (m^2, m*rad, rad^2); given as 9 values or a 3x3 array, kept as a read-only
    float64 vector of 9, sent as float32 (so each value must fit float32).

    Equality compares the covariance with np.array_equal; instances are unhashable.
    """

    KIND: ClassVar[int] = 10
    FAMILY: ClassVar[Family] = Family.LOCALIZATION
    x: Annotated[Finite, Meta(description="position, m, along x (the arena frame)")]
    y: Annotated[Finite, Meta(description="position, m, along y (the arena frame)")]
    heading: Annotated[Finite, Meta(description="yaw, rad (not wrapped)")]
    covariance: Annotated[
        Reals | None,
        Meta(description="None, or the 3x3 covariance of (x, y, heading), row-major: "
             "9 float32 (m^2, m*rad, rad^2)"),
    ] = None

    __hash__ = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        c = self.covariance
        if c is None:
            return
        if type(c) is np.ndarray and c.shape == (3, 3):
            force_setattr(self, "covariance", c.reshape(9))  # a view: copied by `vector`
        a = vector(self, "covariance", _F8, length=9)
        # the norm bounds every value and is NaN or inf if one is: numpy only near the limit
        if not math.hypot(*a.tolist()) <= _F32_MAX and not np.abs(a).max() <= _F32_MAX:
            raise fail(self, "covariance", "values must be finite and fit float32")

    def __eq__(self, other: object) -> bool:
        if type(other) is not PositionUpdate:
            return NotImplemented
        if (self.x, self.y, self.heading) != (other.x, other.y, other.heading):
            return False
        a, b = self.covariance, other.covariance
        if a is None or b is None:
            return a is b
        return bool(np.array_equal(a, b))


class MapFragment(Message):
    """A rectangle of an occupancy grid (width * height <= MAX_MAP_CELLS)."""

    KIND: ClassVar[int] = 11
    FAMILY: ClassVar[Family] = Family.LOCALIZATION
    origin_x: Annotated[Finite, Meta(description="corner of cell (0, 0), m, along x")]
    origin_y: Annotated[Finite, Meta(description="corner of cell (0, 0), m, along y")]
    resolution: Annotated[Positive, Meta(description="cell side, m")]
    width: Annotated[int, Meta(ge=1, le=MAX_MAP_CELLS, description="cells along x")]
    height: Annotated[int, Meta(ge=1, le=MAX_MAP_CELLS, description="cells along y")]
    cells: Annotated[
        bytes,
        Meta(max_length=MAX_MAP_CELLS, description="width * height int8 occupancies, "
             "row-major from the origin: -1 unknown, 0..100 percent"),
    ]

    def __post_init__(self) -> None:
        n = self.width * self.height
        if n > MAX_MAP_CELLS:
            raise fail(self, "width", f"width * height = {n}, at most {MAX_MAP_CELLS}")
        if len(self.cells) != n:
            raise fail(self, "cells", f"{len(self.cells)} bytes, expected width * height = {n}")
        if self.cells.translate(None, _OCCUPANCY):
            raise fail(self, "cells", "occupancy values must be -1 (unknown) or 0..100")


class LandmarkDetected(Message):
    """A landmark a robot has seen."""

    KIND: ClassVar[int] = 12
    FAMILY: ClassVar[Family] = Family.LOCALIZATION
    landmark_id: Annotated[U32, Meta(description="the landmark")]
    x: Annotated[Finite, Meta(description="its position, m, along x")]
    y: Annotated[Finite, Meta(description="its position, m, along y")]
    confidence: Annotated[Fraction, Meta(description="0..1")]
