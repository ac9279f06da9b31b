"""Open-system dynamics: the GKSL (Lindblad) generator and its exact integration."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum._expm import expm
from qswarm_net.quantum._validate import (
    as_complex_array,
    as_hermitian,
    as_square,
    validate_density,
)

__all__ = ["evolve_lindblad", "evolve_unitary", "lindblad_rhs", "liouvillian"]

#: Largest Hilbert-space dimension `evolve_lindblad` exponentiates (a 1024 x 1024 generator).
MAX_LINDBLAD_DIM = 32
#: How far the trace may drift in `evolve_lindblad` before the result is refused.
_TRACE_ATOL = 1e-10


def liouvillian(
    H: ArrayLike, jumps: ArrayLike | Sequence[ArrayLike] = (), rates: ArrayLike = ()
) -> NDArray[np.complex128]:
    """The GKSL generator as a (d^2, d^2) matrix acting on row-major vec(rho).

    vec(rho) = rho.reshape(-1), so vec(A rho B) = (A (x) B^T) vec(rho), and
    L = -i (H (x) 1 - 1 (x) H^T) + sum_a g_a (L_a (x) L_a^* - 1/2 (L_a^dag L_a) (x) 1
    - 1/2 1 (x) (L_a^dag L_a)^T), hbar = 1. Raises InvalidStateError for a non-Hermitian
    H, jump operators of the wrong shape or rates that are negative or non-finite.
    """
    h, ops, g = _operators(H, jumps, rates)
    d = h.shape[0]
    eye = np.eye(d)
    gen = -1j * (np.kron(h, eye) - np.kron(eye, h.T))
    if g.size:
        sandwich = np.einsum("a,aij,alm->iljm", g, ops, ops.conj()).reshape(d * d, d * d)
        decay = np.einsum("a,aji,ajl->il", g, ops.conj(), ops)
        gen += sandwich - 0.5 * (np.kron(decay, eye) + np.kron(eye, decay.T))
    return gen


def lindblad_rhs(
    rho: ArrayLike, H: ArrayLike, jumps: ArrayLike | Sequence[ArrayLike], rates: ArrayLike
) -> NDArray[np.complex128]:
    """d rho/dt = -i[H, rho] + sum_a g_a (L_a rho L_a^dag - 1/2 {L_a^dag L_a, rho}).

    The standard GKSL form (hbar = 1). `rho` is any (d, d) matrix or a stack
    (..., d, d) (the map is linear); `jumps` is (K, d, d) or a sequence of K matrices,
    `rates` K non-negative numbers. Raises InvalidStateError for shapes that do not
    fit, NaN/inf, a non-Hermitian H or a negative rate.
    """
    r = as_square(rho, "rho")
    h, ops, g = _operators(H, jumps, rates)
    if r.shape[-1] != h.shape[0]:
        raise InvalidStateError(f"rho: dimension {r.shape[-1]} does not match H ({h.shape[0]})")
    out = -1j * (h @ r - r @ h)
    if g.size:
        decay = np.einsum("a,aji,ajl->il", g, ops.conj(), ops)
        out += np.einsum("a,aij,...jk,alk->...il", g, ops, r, ops.conj(), optimize=True)
        out -= 0.5 * (decay @ r + r @ decay)
    return out


def evolve_lindblad(
    rho: ArrayLike,
    H: ArrayLike,
    jumps: ArrayLike | Sequence[ArrayLike],
    rates: ArrayLike,
    t: ArrayLike,
) -> NDArray[np.complex128]:
    """rho(t) = exp(L t) rho, with the exact exponential of the (d^2, d^2) generator.

    `rho` is a density matrix (d, d), d <= 32; `t` a time >= 0 (-> (d, d)) or an array
    of T times (-> (T, d, d)). Uses a Pade matrix exponential in numpy (`_expm.py`, the
    method of scipy.linalg.expm); the result is re-Hermitised and its trace checked (to
    1e-10). Raises InvalidStateError for a bad state, operators
    or times, or a trace that drifted.
    """
    r = validate_density(rho)
    if r.ndim != 2:
        raise InvalidStateError(f"rho: expected one (d, d) density matrix, got {r.shape}")
    d = r.shape[0]
    if d > MAX_LINDBLAD_DIM:
        raise InvalidStateError(
            f"rho: d = {d} needs a {d * d} x {d * d} generator; evolve_lindblad takes "
            f"d <= {MAX_LINDBLAD_DIM}"
        )
    times = _times(t)
    gen = liouvillian(H, jumps, rates)
    if gen.shape[0] != d * d:
        raise InvalidStateError(f"rho: dimension {d} does not match H ({np.shape(H)})")

    props = expm(times.reshape(-1, 1, 1) * gen)
    out = (props @ r.reshape(-1)).reshape(-1, d, d)
    out = (out + np.conj(np.swapaxes(out, -1, -2))) * 0.5
    drift = np.abs(np.trace(out, axis1=-2, axis2=-1).real - 1.0)
    if np.any(drift > _TRACE_ATOL):
        raise InvalidStateError(
            f"evolve_lindblad: trace drifted by {float(drift.max()):.3g}; "
            "the generator or the times are too large for an accurate exponential"
        )
    return out[0] if np.ndim(t) == 0 else out.reshape((*times.shape, d, d))


def evolve_unitary(rho: ArrayLike, H: ArrayLike, t: ArrayLike) -> NDArray[np.complex128]:
    """U rho U^dag with U = exp(-i H t) (hbar = 1), U from eigh(H).

    `rho` (d, d) is any matrix; `t` a time (-> (d, d)) or an array of T times
    (-> (T, d, d)). Raises InvalidStateError for a non-Hermitian H or shapes that differ.
    """
    r = as_square(rho, "rho")
    h = as_hermitian(H, "H")
    if r.ndim != 2 or h.ndim != 2 or r.shape != h.shape:
        raise InvalidStateError(f"rho, H: expected two (d, d) matrices, got {r.shape}, {h.shape}")
    times = _times(t, allow_negative=True)
    w, v = np.linalg.eigh(h)
    phases = np.exp(-1j * times.reshape(-1, 1) * w)
    u = (v[None, :, :] * phases[:, None, :]) @ v.conj().T
    out = u @ r @ np.conj(np.swapaxes(u, -1, -2))
    return out[0] if np.ndim(t) == 0 else out.reshape(times.shape + r.shape)


def _operators(
    H: ArrayLike, jumps: ArrayLike | Sequence[ArrayLike], rates: ArrayLike
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.float64]]:
    """Checked (H, jumps (K, d, d), rates (K,))."""
    h = as_hermitian(H, "H")
    if h.ndim != 2:
        raise InvalidStateError(f"H: expected one (d, d) matrix, got {h.shape}")
    d = h.shape[0]
    try:
        g = np.asarray(rates, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidStateError(f"rates: not real numbers ({err})") from err
    if not np.isfinite(g).all() or (g < 0).any():
        raise InvalidStateError(f"rates: must be finite and >= 0, got {g.tolist()}")
    raw = as_complex_array(jumps, "jumps")
    if raw.size == 0:
        ops = np.zeros((0, d, d), dtype=np.complex128)
    else:
        ops = as_square(raw, "jumps")
        if ops.ndim == 2:
            ops = ops[None]
    if ops.shape != (g.size, d, d):
        raise InvalidStateError(
            f"jumps: expected {g.size} operators of shape ({d}, {d}) (one per rate), "
            f"got {ops.shape}"
        )
    return h, ops, g


def _times(t: ArrayLike, *, allow_negative: bool = False) -> NDArray[np.float64]:
    try:
        times = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidStateError(f"t: not real numbers ({err})") from err
    if times.ndim > 1 or not np.isfinite(times).all():
        raise InvalidStateError(f"t: expected a finite time or a 1-D array of times, got {t!r}")
    if not allow_negative and (times < 0).any():
        raise InvalidStateError("t: times must be >= 0 (the dissipative map runs forward only)")
    return times
