"""Encodings of a robot's position into qubits, and the maps position <-> state."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import reduce
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from protocol.enums import Encoding
from qswarm_net.errors import ConfigError, InvalidStateError
from qswarm_net.quantum._partial import qubit_marginals
from qswarm_net.quantum._validate import (
    DEFAULT_ATOL,
    as_complex_array,
    state_norms2,
    validate_density,
)

__all__ = [
    "DEFAULT_ENCODING",
    "ENCODINGS",
    "Encoding",
    "Position",
    "encoding_dim",
    "get_encoding",
    "position_from_state",
    "state_from_position",
]

#: How far outside [0, 1] a coordinate may stray (rounding) before it is an error.
_RANGE_SLACK = 1e-9


ENCODINGS: Mapping[str, Encoding] = MappingProxyType({e.label: e for e in Encoding})
"""Every `protocol.Encoding` by its label ("line", "plane", "plane+s")."""
DEFAULT_ENCODING = "plane+s"


def get_encoding(name: str) -> Encoding:
    """The `Encoding` labelled `name`; raises ConfigError listing the allowed labels."""
    try:
        return ENCODINGS[name]
    except (KeyError, TypeError):
        allowed = ", ".join(ENCODINGS)
        raise ConfigError("encoding", f"unknown {name!r}; allowed: {allowed}") from None


def encoding_dim(name: str) -> int:
    """State dimension d of the encoding `name` (line: 4, plane: 4, plane+s: 8)."""
    return get_encoding(name).dim


@dataclass(frozen=True, slots=True)
class Position:
    """Qubit marginals read back from states: P(qubit = 1) for each labelled qubit.

    Each field is a float for one state, an (N,) array for N states, or None when the
    encoding has no such qubit.
    """

    encoding: str
    x: float | NDArray[np.float64]
    y: float | NDArray[np.float64] | None = None
    s: float | NDArray[np.float64] | None = None

    def as_dict(self) -> dict[str, float | NDArray[np.float64]]:
        """The encoding's coordinates only, e.g. {"x": ..., "s": ...} for `line`."""
        return {label: getattr(self, label) for label in ENCODINGS[self.encoding].qubit_labels}


def state_from_position(
    x: ArrayLike, y: ArrayLike | None = None, s: ArrayLike | None = None
) -> NDArray[np.complex128]:
    """The product state prod_q (sqrt(1-v_q)|0> + sqrt(v_q)|1>) of coordinates in [0, 1].

    The arguments given pick the encoding: x, s -> `line`; x, y -> `plane`;
    x, y, s -> `plane+s` (first qubit most significant). Scalars give shape (d,);
    arrays of N (broadcast together) give (N, d). Values within 1e-9 of [0, 1] are clipped.
    Raises InvalidStateError naming the argument that is missing, non-finite or out of range.
    """
    given = [("x", x)] + [(n, v) for n, v in (("y", y), ("s", s)) if v is not None]
    if len(given) == 1:
        raise InvalidStateError(
            "state_from_position: give y (plane), s (line) or both (plane+s) besides x"
        )
    coords = [_unit_interval(v, n) for n, v in given]
    try:
        coords = list(np.broadcast_arrays(*coords))
    except ValueError as err:
        shapes = ", ".join(f"{n}: {c.shape}" for (n, _), c in zip(given, coords, strict=True))
        raise InvalidStateError(f"state_from_position: shapes do not broadcast ({shapes})") from err
    amps = [np.stack([np.sqrt(1.0 - c), np.sqrt(c)], axis=-1) for c in coords]
    batch = coords[0].shape
    psi = reduce(lambda a, b: (a[..., :, None] * b[..., None, :]).reshape((*batch, -1)), amps)
    return psi.astype(np.complex128)


def position_from_state(
    psi_or_rho: ArrayLike,
    encoding: str,
    *,
    kind: Literal["auto", "state", "density"] = "auto",
) -> Position:
    """Read each qubit's P(qubit = 1) back from states or density matrices.

    Accepts a state (d,), N states (N, d), a density matrix (d, d) or a stack (N, d, d).
    With kind="auto" a square (d, d) input is a density matrix when it is a valid one,
    otherwise d state vectors: N unit-norm states can never form a density matrix, since
    Tr(rho^2) <= 1 < d. Pass kind explicitly to skip that test. States are normalised.
    Raises InvalidStateError if the dimension does not match the encoding.
    """
    enc = get_encoding(encoding)
    arr = as_complex_array(psi_or_rho, "psi_or_rho")
    if kind not in ("auto", "state", "density"):
        raise ConfigError("kind", f"unknown {kind!r}; allowed: auto, state, density")
    if arr.shape[-1:] != (enc.dim,):
        raise InvalidStateError(
            f"psi_or_rho: encoding {enc.label!r} needs d = {enc.dim}, got shape {arr.shape}"
        )
    if kind == "auto":
        kind = "density" if arr.ndim == 3 or _is_density(arr, enc.dim) else "state"
    if kind == "density":
        if arr.ndim not in (2, 3):
            raise InvalidStateError(f"psi_or_rho: expected (d, d) or (N, d, d), got {arr.shape}")
        probs = np.diagonal(validate_density(arr, name="psi_or_rho"), axis1=-2, axis2=-1).real
    else:
        if arr.ndim not in (1, 2):
            raise InvalidStateError(f"psi_or_rho: expected (d,) or (N, d) states, got {arr.shape}")
        n2 = state_norms2(arr, "psi_or_rho")
        probs = (arr.real**2 + arr.imag**2) / n2[..., None]
    marg = qubit_marginals(probs)
    values = {
        label: (float(marg[k]) if marg.ndim == 1 else marg[:, k])
        for k, label in enumerate(enc.qubit_labels)
    }
    return Position(encoding=enc.label, **values)


def _is_density(arr: NDArray[np.complex128], d: int) -> bool:
    """True for one (d, d) matrix that passes `validate_density`."""
    if arr.shape != (d, d):
        return False
    try:
        validate_density(arr, DEFAULT_ATOL)
    except InvalidStateError:
        return False
    return True


def _unit_interval(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """`value` as a float array of at most one dimension inside [0, 1]."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidStateError(f"{name}: not a real number or array ({err})") from err
    if arr.ndim > 1:
        raise InvalidStateError(f"{name}: expected a scalar or an array of N, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidStateError(f"{name}: contains NaN or inf")
    if arr.size and (arr.min() < -_RANGE_SLACK or arr.max() > 1.0 + _RANGE_SLACK):
        raise InvalidStateError(
            f"{name}: must lie in [0, 1], got values in [{arr.min():g}, {arr.max():g}]"
        )
    return np.clip(arr, 0.0, 1.0)
