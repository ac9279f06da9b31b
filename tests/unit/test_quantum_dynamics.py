"""The GKSL generator and its exact integration against closed-form solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum import evolve_lindblad, evolve_unitary, lindblad_rhs, liouvillian

from testkit import random_rho

SEEDS = [0, 1, 2]
SZ = np.diag([1.0, -1.0])
SX = np.array([[0, 1.0], [1, 0]])
LOWER = np.array([[0, 1.0], [0, 0]])  # sigma_minus = |0><1|: decay |1> -> |0>
P0 = np.diag([1.0, 0])


def random_hermitian(rng: np.random.Generator, d: int) -> np.ndarray:
    a = rng.normal(size=(d, d)) + 1j * rng.normal(size=(d, d))
    return (a + a.conj().T) / 2


def random_jumps(rng: np.random.Generator, k: int, d: int) -> np.ndarray:
    return rng.normal(size=(k, d, d)) + 1j * rng.normal(size=(k, d, d))


@pytest.mark.parametrize(("de", "a", "b"), [(1.0, 0.25, 0.25), (0.3, 0.6, 0.1 - 0.2j), (4, 1, 0)])
def test_paper_qubit_example(de: float, a: float, b: complex) -> None:
    # H = dE/2 sigma_z, L = |0><0|, gamma = 1: by hand, -i[H, rho] = -i dE [[0, b], [-b*, 0]]
    # and L rho L - 1/2{L, rho} = [[0, -b/2], [-b*/2, 0]]
    rho = np.array([[a, b], [np.conj(b), 1 - a]])
    expected = -1j * de * np.array([[0, b], [-np.conj(b), 0]]) + np.array(
        [[0, -b / 2], [-np.conj(b) / 2, 0]]
    )
    np.testing.assert_allclose(lindblad_rhs(rho, de / 2 * SZ, [P0], [1.0]), expected, atol=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("d", [2, 4, 8])
def test_generator_is_trace_free_and_hermiticity_preserving(seed: int, d: int) -> None:
    rng = np.random.default_rng(seed)
    h, rho = random_hermitian(rng, d), random_rho(rng, d)
    jumps, rates = random_jumps(rng, 3, d), rng.random(3)
    out = lindblad_rhs(rho, h, jumps, rates)
    assert abs(np.trace(out)) < 1e-12
    np.testing.assert_allclose(out, out.conj().T, atol=1e-12)
    # the superoperator acts on row-major vec(rho)
    gen = liouvillian(h, jumps, rates)
    np.testing.assert_allclose(gen @ rho.reshape(-1), out.reshape(-1), atol=1e-12)
    stack = np.stack([rho, rho.T])
    np.testing.assert_allclose(lindblad_rhs(stack, h, jumps, rates)[0], out, atol=1e-13)


def test_the_papers_sandwich_breaks_the_trace_for_a_non_symmetric_jump() -> None:
    # L^T rho L^* - 1/2{L^dag L, rho} with L = sigma_minus moves population the wrong way
    # and is not trace-preserving: the reason the standard form is implemented.
    rho = np.diag([0.2, 0.8])
    paper = LOWER.T @ rho @ LOWER.conj() - 0.5 * (LOWER.T @ LOWER @ rho + rho @ LOWER.T @ LOWER)
    assert abs(np.trace(paper)) == pytest.approx(0.6)
    ours = lindblad_rhs(rho, np.zeros((2, 2)), [LOWER], [1.0])
    np.testing.assert_allclose(ours, np.diag([0.8, -0.8]), atol=1e-15)


@pytest.mark.parametrize(("omega", "gamma"), [(1.0, 0.5), (3.0, 0.1), (0.0, 2.0)])
def test_amplitude_damping_closed_form(omega: float, gamma: float) -> None:
    rho0 = np.array([[0.3, 0.2 - 0.4j], [0.2 + 0.4j, 0.7]])
    times = np.array([0.0, 0.5, 1.0, 3.0])
    out = evolve_lindblad(rho0, omega / 2 * SZ, [LOWER], [gamma], times)
    assert out.shape == (4, 2, 2)
    for t, rho in zip(times, out, strict=True):
        p1 = 0.7 * math.exp(-gamma * t)
        coh = (0.2 - 0.4j) * np.exp((-1j * omega - gamma / 2) * t)
        expected = np.array([[1 - p1, coh], [np.conj(coh), p1]])
        np.testing.assert_allclose(rho, expected, atol=1e-12)
        assert abs(np.trace(rho) - 1) < 1e-12
        np.testing.assert_array_equal(rho, rho.conj().T)


def test_dephasing_closed_form() -> None:
    # L = sigma_z at rate g: coherences decay as exp(-2 g t), populations stay
    rho0 = np.array([[0.5, 0.5], [0.5, 0.5]])
    rho = evolve_lindblad(rho0, np.zeros((2, 2)), [SZ], [0.25], 2.0)
    assert rho.shape == (2, 2)
    np.testing.assert_allclose(rho, [[0.5, 0.5 * math.exp(-1)], [0.5 * math.exp(-1), 0.5]])


@pytest.mark.parametrize("seed", SEEDS)
def test_semigroup_and_three_qubits(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, rho = random_hermitian(rng, 8), random_rho(rng, 8)
    jumps, rates = random_jumps(rng, 2, 8), rng.random(2)
    once = evolve_lindblad(rho, h, jumps, rates, 0.7)
    twice = evolve_lindblad(evolve_lindblad(rho, h, jumps, rates, 0.3), h, jumps, rates, 0.4)
    np.testing.assert_allclose(once, twice, atol=1e-12)
    assert abs(np.trace(once) - 1) < 1e-12
    assert np.linalg.eigvalsh(once).min() > -1e-12
    np.testing.assert_allclose(evolve_lindblad(rho, h, jumps, rates, 0.0), rho, atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_unitary_evolution(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, rho = random_hermitian(rng, 4), random_rho(rng, 4)
    times = np.array([0.2, 1.5])
    unitary = evolve_unitary(rho, h, times)
    lindblad = evolve_lindblad(rho, h, [], [], times)
    np.testing.assert_allclose(unitary, lindblad, atol=1e-12)
    # closed form for a qubit: rho_01 picks up exp(-i omega t)
    out = evolve_unitary(np.full((2, 2), 0.5), 0.5 * SZ, 2.0)
    assert out[0, 1] == pytest.approx(0.5 * np.exp(-2j))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"H": SX + 0.1j * SZ}, "H: not Hermitian"),
        ({"rates": [-1.0]}, "rates"),
        ({"jumps": [LOWER, LOWER]}, "one per rate"),
        ({"t": -1.0}, "t: times must be >= 0"),
        ({"t": [[1.0]]}, "1-D"),
        ({"rho": np.eye(2)}, "rho: trace"),
    ],
)
def test_evolve_lindblad_errors(kwargs: dict, match: str) -> None:
    args = {"rho": np.eye(2) / 2, "H": SZ, "jumps": [LOWER], "rates": [1.0], "t": 1.0} | kwargs
    with pytest.raises(InvalidStateError, match=match):
        evolve_lindblad(**args)


def test_evolve_lindblad_refuses_large_dimensions() -> None:
    with pytest.raises(InvalidStateError, match="d <= 32"):
        evolve_lindblad(np.eye(64) / 64, np.zeros((64, 64)), [], [], 1.0)
