"""Messages of the gateway round protocol (protocol 1.2): the constant-size round update and
a site's partial sums, for swarms whose reports a gateway per site adds up.

Their matrices and exact vectors travel as `bytes` of little-endian float64 (complex128 as
(re, im) pairs), not as the float32 vectors of kinds 70-71: a receiver recomputes from them
what the coordinator computed (F_i, gamma_i), and rho_swarm from sums of hundreds of states,
so they must arrive as the sender held them.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np
from msgspec import Meta

from protocol.enums import Encoding, Family
from protocol.messages._base import Message
from protocol.messages._checks import fail
from protocol.messages._fields import (
    U32,
    U32_MAX,
    Finite,
    Fraction,
    NonNegative,
    Positive,
    RobotIds,
)
from protocol.messages._vectors import NORM_TOLERANCE

__all__ = ["MAX_SITES", "PartialDensity", "RoundUpdate", "as_received", "complex_bytes",
           "gateway_id", "site_of"]

_C16 = np.dtype("<c16")
_DIMS = frozenset(e.dim for e in Encoding)
_ROUND = Meta(description="the round of the algorithm")
_F32_HALF_TINY = 2.0**-150


MAX_SITES = 4096
"""Gateways a swarm may have (sites 0..4095): their ids, 2**32 - 1 - site, are above every
robot id a swarm uses."""


def gateway_id(site: int) -> int:
    """The node id of site `site`'s gateway, the sender of its PartialDensity: counted down
    from 2**32 - 1, above every robot id a swarm uses."""
    return U32_MAX - site


def site_of(robot_id: int | np.ndarray, sites: int) -> int | np.ndarray:
    """The site (0..sites - 1) whose gateway takes robot `robot_id`'s reports."""
    return robot_id % sites


def as_received(amplitudes: np.ndarray) -> np.ndarray:
    """The complex128 amplitudes a receiver decodes from a frame carrying `amplitudes` as a
    StateReport or MixingUpdate vector does: float32 real parts when every imaginary part is
    0 in float32, else complex64 (what the coordinator sees of a robot's reported psi)."""
    a = np.asarray(amplitudes, dtype=np.complex128)
    if np.all(np.abs(a.imag) <= _F32_HALF_TINY):
        return a.real.astype(np.float32).astype(np.complex128)
    return a.astype(np.complex64).astype(np.complex128)


def complex_bytes(values: np.ndarray) -> bytes:
    """A complex array as the little-endian complex128 bytes of these messages."""
    return np.ascontiguousarray(values, dtype=_C16).tobytes()


def _complex(msg: Message, name: str, data: bytes, count: int | None) -> np.ndarray:
    if len(data) % 16 or (count is not None and len(data) != 16 * count):
        want = "a multiple of 16" if count is None else str(16 * count)
        raise fail(msg, name, f"{len(data)} bytes, expected {want} (complex128 values)")
    a = np.frombuffer(data, dtype=_C16)
    if not np.all(np.isfinite(a)):
        raise fail(msg, name, "values must be finite")
    return a



def _same_fields(a: object, b: object) -> bool:
    """Field by field, arrays by np.array_equal: the equality of a message with arrays."""
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
               for x, y in ((getattr(a, n), getattr(b, n)) for n in a.__struct_fields__))

class RoundUpdate(Message, eq=False):
    """The coordinator's update for round `round` in gateway mode: one frame for the whole
    swarm, whatever its size (protocol 1.2).

    Each addressed robot computes its own mixing factor with the strategy's rule,
    gamma_i = clip(gamma_min + kappa (1 - F_i) D_k, 0, gamma_max), rounded to float32 as a
    MixingUpdate would carry it, where F_i = |<psi_T|psi_i>|^2 of the psi it last reported
    (as the coordinator decoded it, `as_received`), or `fidelity`, the swarm's
    <psi_T|rho_swarm|psi_T>, if its id is in `unheard` (the coordinator never heard from
    it). It then applies psi <- normalize(psi + gamma_i (psi_T - psi)) with psi_T as a
    MixingUpdate delivers it (float32, `target_received`), takes its round step, and keeps
    the cloud (x, y, sigma) as the round's TargetCloud. Addressed: every robot except the
    ids in `excluded` (robots the coordinator knew that are no longer members).
    """

    KIND: ClassVar[int] = 75
    FAMILY: ClassVar[Family] = Family.UPDATE
    MINOR: ClassVar[int] = 2
    round: Annotated[U32, _ROUND]
    distance: Annotated[Fraction, Meta(description="D_k, the round's trace distance, 0..1")]
    target: Annotated[bytes, Meta(max_length=16 * max(_DIMS), description=(
        "psi_T: 4 or 8 complex128 amplitudes, unit norm within NORM_TOLERANCE"))]
    fidelity: Annotated[Fraction, Meta(description=(
        "<psi_T|rho_swarm|psi_T>: the F_i of a robot in `unheard`, 0..1"))]
    gamma_min: Annotated[Fraction, Meta(description="the rule's floor, 0..1")]
    kappa: Annotated[NonNegative, Meta(description="the rule's gain of (1 - F_i) D_k, >= 0")]
    gamma_max: Annotated[Fraction, Meta(description="the rule's ceiling, 0..1")]
    x: Annotated[Finite, Meta(description="the target cloud's centre, m, along x")]
    y: Annotated[Finite, Meta(description="the target cloud's centre, m, along y")]
    sigma: Annotated[Positive, Meta(description="the target cloud's standard deviation, m")]
    unheard: Annotated[RobotIds, Meta(description=(
        "addressed members the coordinator never heard from; a read-only uint32 vector"))]
    excluded: Annotated[RobotIds, Meta(description=(
        "robots not addressed (known, no longer members); a read-only uint32 vector"))]

    def __post_init__(self) -> None:
        psi = _complex(self, "target", self.target, None)
        if psi.shape[0] not in _DIMS:
            raise fail(self, "target", f"{psi.shape[0]} amplitudes, expected one of "
                       f"{sorted(_DIMS)}")
        norm = float(np.linalg.norm(psi))
        if abs(norm - 1.0) > NORM_TOLERANCE:
            raise fail(self, "target", f"norm {norm:.6g}, expected 1 within {NORM_TOLERANCE}")
        if self.gamma_min > self.gamma_max:
            raise fail(self, "gamma_min", f"{self.gamma_min} exceeds gamma_max "
                       f"{self.gamma_max}")

    def __eq__(self, other: object) -> bool:
        if type(other) is not RoundUpdate:
            return NotImplemented
        return _same_fields(self, other)

    __hash__ = None  # type: ignore[assignment]

    @property
    def target_psi(self) -> np.ndarray:
        """psi_T as sent: a read-only complex128 vector."""
        return np.frombuffer(self.target, dtype=_C16)

    def target_received(self) -> np.ndarray:
        """psi_T as a MixingUpdate of the same round delivers it (float32 on the wire)."""
        return as_received(self.target_psi)


class PartialDensity(Message, eq=False):
    """A gateway's sums over its site's fresh StateReports of round `round`, sent to the
    coordinator once a round (protocol 1.2); the coordinator adds the partials of every
    site and divides by the total weight, so rho_swarm is the mean of the reporters' states
    as if it had heard them itself.

    Each report i weighs w_i = 1 and its state rho_i = |psi_i><psi_i| / <psi_i|psi_i>.
    `rate_round`, `gamma_sum` and `gamma_count` are the previous round's gammas of the
    site's reporters of that round (with that round's D, `RoundUpdate`): the rate of the
    strategy's model, one round late (docs/distributed.md); gamma_count 0: not known.
    """

    KIND: ClassVar[int] = 76
    FAMILY: ClassVar[Family] = Family.QUANTUM
    MINOR: ClassVar[int] = 2
    round: Annotated[U32, Meta(description="the round the reports answered")]
    site: Annotated[U32, Meta(description="the gateway's site, 0..gateways - 1")]
    encoding: Annotated[Encoding, Meta(description="the reports' encoding (d = its dim)")]
    rho_sum: Annotated[bytes, Meta(max_length=16 * max(_DIMS) ** 2, description=(
        "sum w_i rho_i: d x d complex128, row-major"))]
    weight: Annotated[NonNegative, Meta(description="sum w_i: the reports summed")]
    reporters: Annotated[RobotIds, Meta(description=(
        "the robots whose reports are summed; a read-only uint32 vector"))]
    sighted: Annotated[NonNegative, Meta(description=(
        "sum s_i over the reports with s_i >= the sighting threshold"))]
    sighted_x: Annotated[Finite, Meta(description="sum s_i x_i over them, m")]
    sighted_y: Annotated[Finite, Meta(description="sum s_i y_i over them, m")]
    score_sum: Annotated[bytes, Meta(max_length=16 * max(_DIMS) ** 2, description=(
        "sum of the reports' position-encoded states: d x d complex128, row-major"))]
    metres_sum: Annotated[NonNegative, Meta(description=(
        "sum of the reporters' distances to the target, m"))]
    rate_round: Annotated[U32, Meta(description="the round gamma_sum belongs to")]
    gamma_sum: Annotated[NonNegative, Meta(description="sum gamma_i of that round's reporters")]
    gamma_count: Annotated[U32, Meta(description="that round's reporters summed, 0: none")]

    def __post_init__(self) -> None:
        d = self.encoding.dim
        _complex(self, "rho_sum", self.rho_sum, d * d)
        _complex(self, "score_sum", self.score_sum, d * d)
        if self.reporters.shape[0] != int(self.weight):
            raise fail(self, "reporters", f"{self.reporters.shape[0]} ids, expected weight "
                       f"{self.weight:g}")

    def __eq__(self, other: object) -> bool:
        if type(other) is not PartialDensity:
            return NotImplemented
        return _same_fields(self, other)

    __hash__ = None  # type: ignore[assignment]

    def matrix(self, name: str = "rho_sum") -> np.ndarray:
        """`rho_sum` or `score_sum` as a read-only (d, d) complex128 array."""
        d = self.encoding.dim
        return np.frombuffer(getattr(self, name), dtype=_C16).reshape(d, d)
