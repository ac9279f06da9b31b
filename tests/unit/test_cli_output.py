"""What `qswarm run` prints: distances, rho_swarm at 80 columns, progress without a terminal."""

from __future__ import annotations

import io
import re

import numpy as np
from rich.console import Console

from qswarm_net.cli._matrix import basis_labels, matrix_lines, population_lines
from qswarm_net.cli._progress import RoundProgress
from qswarm_net.cli._summary import _fmt


def _density(rng: np.random.Generator, dim: int, *, real: bool) -> np.ndarray:
    a = rng.normal(size=(dim, dim)) + (0 if real else 1j * rng.normal(size=(dim, dim)))
    rho = a @ a.conj().T
    return rho / np.trace(rho)


def test_small_distances_are_not_printed_as_zero():
    assert _fmt(4.2e-7) == "4.200e-07" and float(_fmt(4.2e-7)) == 4.2e-7
    assert _fmt(0.0123456) == "0.012346" and _fmt(None) == "-"


def test_populations_and_a_real_matrix_fit_80_columns_with_labels():
    rho = _density(np.random.default_rng(3), 8, real=True)
    pops = population_lines(rho)
    assert all(len(line) <= 80 for line in pops)
    found = re.findall(r"(\|[01]{3}>) ([0-9.]+)", " ".join(pops))
    assert [label for label, _ in found] == basis_labels(8)
    assert np.allclose([float(v) for _, v in found], np.diag(rho).real, atol=5e-4)
    lines = matrix_lines(rho)
    assert all(len(line) <= 80 for line in lines)
    assert lines[0].split() == basis_labels(8)
    values = np.array([[float(v) for v in line.split()[1:]] for line in lines[1:]])
    assert np.allclose(values, rho.real, atol=1e-4)


def test_a_complex_matrix_shows_its_imaginary_parts():
    rho = _density(np.random.default_rng(4), 4, real=False)
    rows = [line.split()[1:] for line in matrix_lines(rho)[1:]]
    values = np.array([[complex(v) for v in row] for row in rows])
    assert np.allclose(values, rho, atol=1e-4)  # 4 decimals per part
    assert basis_labels(4) == ["|00>", "|01>", "|10>", "|11>"]


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_without_a_terminal_progress_is_a_line_about_every_10_s_and_the_last_round():
    out = io.StringIO()
    clock = _Clock()
    progress = RoundProgress(Console(file=out, width=80), 40, clock=clock)
    assert not Console(file=out).is_terminal
    progress.start()
    for k in range(41):  # one round every 0.75 s: 30 s in all
        clock.now = 0.75 * k
        progress.update({"round": k, "trace_distance": 0.5 / (k + 1), "reports": 3,
                         "missing": 0})
    progress.stop()
    lines = out.getvalue().splitlines()
    rounds = [int(re.match(r"round (\d+)/40 ", line)[1]) for line in lines]
    times = [0.75 * k for k in rounds]
    assert rounds[-1] == 40 and len(lines) == 3  # at 10.5 s and 21 s, and the last at 30 s
    assert times[0] >= 10 and times[1] - times[0] >= 10
    assert "D = 1.220e-02  reports 3  missing 0  (30 s)" in lines[-1]
