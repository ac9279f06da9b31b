"""The robots' state update and the dephasing operators of the coordinator's noise model.

`mix_states` is the one implementation of psi_i <- normalize(psi_i + gamma_i (psi_T - psi_i)):
the robot agents apply it to their own state each round, the offline model to all robots at
once. docs/algorithm.md section 1 ("The per-robot update") derives it.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum._validate import normalized_states

__all__ = ["dephasing_jumps", "mix_states"]

_PHASE_EPS = 1e-12  # |<psi_T|psi>| below this: orthogonal, no phase to align to


@lru_cache(maxsize=8)
def dephasing_jumps(d: int) -> NDArray[np.complex128]:
    """The jump operators of independent dephasing: Z on each qubit, shape (q, d, d).

    Qubit 0 is the most significant. Raises InvalidStateError if d is not a power of 2.
    """
    q = int(d).bit_length() - 1
    if d < 2 or 1 << q != d:
        raise InvalidStateError(f"rho: dimension {d} is not a power of 2 (a register of qubits)")
    index = np.arange(d)
    bits = (index[None, :] >> (q - 1 - np.arange(q))[:, None]) & 1  # (q, d)
    diag = 1.0 - 2.0 * bits
    ops = np.zeros((q, d, d), dtype=np.complex128)
    ops[:, index, index] = diag
    ops.setflags(write=False)
    return ops



def mix_states(psis: ArrayLike, gammas: ArrayLike, target: ArrayLike) -> NDArray[np.complex128]:
    """psi_i <- normalize(psi_i + gamma_i (psi_T - psi_i)) for N robots at once.

    `psis` (N, d) or one state (d,); `gammas` (N,) or a scalar, each in [0, 1]; `target`
    psi_T (d,). Inputs are normalised first. psi_T is taken in the phase that makes
    <psi_T|psi_i> real and positive (the same target ray, so the update depends only on
    the physical state, not on its global phase; a no-op for the non-negative amplitudes
    of positions); for psi_i orthogonal to psi_T it is used as given. The result therefore
    never has zero norm for gamma > 0. Returns the shape of `psis`.
    Raises InvalidStateError for NaN/inf, zero-norm states, mismatched shapes or a gamma
    outside [0, 1].
    """
    if np.ndim(psis) == 1 and np.ndim(gammas) == 0:
        return _mix_one(psis, gammas, target)
    psi = normalized_states(psis, "psis")
    target_psi = normalized_states(target, "target", ndims=(1,))
    if target_psi.shape[0] != psi.shape[-1]:
        raise InvalidStateError(
            f"target: dimension {target_psi.shape[0]} does not match the states' {psi.shape[-1]}"
        )
    single = psi.ndim == 1
    p = psi[None, :] if single else psi
    try:
        g = np.broadcast_to(np.asarray(gammas, dtype=np.float64), p.shape[:1])
    except (TypeError, ValueError) as err:
        raise InvalidStateError(f"gammas: expected {p.shape[0]} numbers ({err})") from err
    if not (np.isfinite(g).all() and (g >= 0.0).all() and (g <= 1.0).all()):
        raise InvalidStateError("gammas: each gamma must be a finite number in [0, 1]")
    overlap = p @ target_psi.conj()  # <psi_T|psi_i>
    size = np.abs(overlap)
    phase = np.where(size > _PHASE_EPS, overlap / np.where(size > _PHASE_EPS, size, 1.0), 1.0)
    aligned = phase[:, None] * target_psi[None, :]
    out = p + g[:, None] * (aligned - p)
    # <aligned|out> = (1 - g)|<psi_T|psi>| + g > 0 for g > 0, and out = psi for g = 0.
    norms = np.sqrt(
        np.einsum("ij,ij->i", out.real, out.real) + np.einsum("ij,ij->i", out.imag, out.imag)
    )
    out /= norms[:, None]
    return out[0] if single else out


def _mix_one(psi_in: ArrayLike, gamma_in: ArrayLike, target: ArrayLike) -> NDArray[np.complex128]:
    """`mix_states` for one robot (what every agent does each round): the same update and
    checks, without the array machinery that only pays off for many robots."""
    psi = np.asarray(psi_in, dtype=np.complex128)
    t = np.asarray(target, dtype=np.complex128)
    if t.ndim != 1 or t.shape[0] != psi.shape[0]:
        raise InvalidStateError(
            f"target: shape {t.shape} does not match the state's dimension {psi.shape[0]}"
        )
    g = float(gamma_in)
    if not 0.0 <= g <= 1.0:  # also refuses NaN
        raise InvalidStateError("gammas: each gamma must be a finite number in [0, 1]")
    n_psi = float(np.vdot(psi, psi).real)
    n_t = float(np.vdot(t, t).real)
    # scalars: math's sqrt and isfinite (sqrt is correctly rounded, as numpy's), without
    # numpy's cost per call on a Python float
    if not (math.isfinite(n_psi) and math.isfinite(n_t)) or n_psi <= 0.0 or n_t <= 0.0:
        which = "psis" if not (math.isfinite(n_psi) and n_psi > 0.0) else "target"
        raise InvalidStateError(f"{which}: a state must be finite and of non-zero norm")
    psi = psi / math.sqrt(n_psi)
    t = t / math.sqrt(n_t)
    overlap = complex(np.vdot(t, psi))  # <psi_T|psi>
    size = abs(overlap)
    aligned = t * (overlap / size) if size > _PHASE_EPS else t
    out = psi + g * (aligned - psi)
    return out / math.sqrt(float(np.vdot(out, out).real))
