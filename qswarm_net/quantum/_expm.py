"""The matrix exponential in numpy alone: scaling and squaring with a [13/13] Pade
approximant (Higham, "The scaling and squaring method for the matrix exponential
revisited", SIAM J. Matrix Anal. Appl. 26, 2005), the method of scipy.linalg.expm."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["expm"]

# The [13/13] Pade coefficients b_0 .. b_13 and the 1-norm up to which they are accurate
# to double precision without scaling (Higham 2005, table 2.3).
_B13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
        129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
        40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def _expm_one(a: NDArray[np.complex128]) -> NDArray[np.complex128]:
    norm = float(np.linalg.norm(a, 1))
    squarings = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > _THETA13 else 0
    a = a / (2.0**squarings)
    b = _B13
    ident = np.eye(a.shape[0], dtype=a.dtype)
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2)
             + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * ident)
    v = (a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2)
         + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * ident)
    r = np.linalg.solve(v - u, v + u)
    for _ in range(squarings):
        r = r @ r
    return r


def expm(a: NDArray[np.complexfloating]) -> NDArray[np.complex128]:
    """exp(A) of a square matrix (n, n), or of each of a stack (..., n, n)."""
    arr = np.asarray(a, dtype=np.complex128)
    if arr.ndim == 2:
        return _expm_one(arr)
    flat = arr.reshape(-1, *arr.shape[-2:])
    return np.stack([_expm_one(m) for m in flat]).reshape(arr.shape)
