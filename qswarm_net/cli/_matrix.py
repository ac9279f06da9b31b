"""A density matrix as text that fits 80 columns: populations with basis labels, or the
whole matrix (real parts alone when it is real)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_REAL_TOLERANCE = 5e-5


def basis_labels(dim: int) -> list[str]:
    """|00>, |01>, ... for a dimension that is a power of two, else |0>, |1>, ..."""
    qubits = dim.bit_length() - 1
    if dim == 1 << qubits and qubits > 0:
        return [f"|{i:0{qubits}b}>" for i in range(dim)]
    return [f"|{i}>" for i in range(dim)]


def population_lines(rho: NDArray[np.complex128], per_line: int = 4) -> list[str]:
    """The diagonal of `rho`, `per_line` labelled entries a line."""
    cells = [f"{label} {rho[i, i].real:.3f}" for i, label in enumerate(basis_labels(len(rho)))]
    return ["  " + "  ".join(cells[i : i + per_line]) for i in range(0, len(cells), per_line)]


def matrix_lines(rho: NDArray[np.complex128]) -> list[str]:
    """Every entry of `rho` under basis labels; real parts alone when every imaginary part
    is below 5e-5 (an 8 x 8 real matrix is 72 columns)."""
    labels = basis_labels(len(rho))
    real = bool(np.all(np.abs(rho.imag) < _REAL_TOLERANCE))
    width = 8 if real else 16

    def cell(z: complex) -> str:
        return f"{z.real:+.4f}" if real else f"{z.real:+.4f}{z.imag:+.4f}j"

    lines = [" " * 6 + "".join(f"{label:>{width}}" for label in labels)]
    for label, row in zip(labels, rho, strict=True):
        lines.append(f"{label:>6}" + "".join(f"{cell(z):>{width}}" for z in row))
    return lines
