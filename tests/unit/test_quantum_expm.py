"""The numpy matrix exponential against SciPy's (a test-only dependency) and identities."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from qswarm_net.quantum import evolve_lindblad, liouvillian
from qswarm_net.quantum._expm import expm

LOWER = np.array([[0, 1], [0, 0]], dtype=complex)
SZ = np.diag([1.0, -1.0]).astype(complex)


@pytest.mark.parametrize("scale", [1e-6, 0.3, 4.0, 60.0, 900.0])
def test_expm_matches_scipy_on_random_matrices(scale):
    rng = np.random.default_rng(7)
    a = scale * (rng.normal(size=(6, 6)) + 1j * rng.normal(size=(6, 6))) / 6
    ours, ref = expm(a), scipy.linalg.expm(a)
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_expm_of_a_hermitian_generator_is_its_eigendecomposition():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(5, 5)) + 1j * rng.normal(size=(5, 5))
    h = (m + m.conj().T) / 2
    w, v = np.linalg.eigh(h)
    exact = (v * np.exp(-1j * w * 1.7)) @ v.conj().T
    np.testing.assert_allclose(expm(-1j * h * 1.7), exact, atol=1e-12)


def test_expm_of_a_stack_and_of_zero():
    a = np.stack([0.5 * SZ, -2.0 * LOWER])
    out = expm(a)
    np.testing.assert_allclose(out[0], np.diag(np.exp([0.5, -0.5])), atol=1e-15)
    np.testing.assert_allclose(out[1], np.eye(2) - 2.0 * LOWER, atol=1e-15)  # nilpotent
    np.testing.assert_allclose(expm(np.zeros((3, 3))), np.eye(3), atol=1e-15)


def test_the_lindblad_propagator_is_the_one_scipy_gave():
    h = 0.7 * SZ + 0.2 * np.array([[0, 1], [1, 0]])
    gen = liouvillian(h, [LOWER, SZ], [0.4, 0.1])
    for t in (0.0, 0.5, 3.0, 40.0):
        np.testing.assert_allclose(expm(t * gen), scipy.linalg.expm(t * gen), atol=1e-12)
    rho0 = np.array([[0.3, 0.2 - 0.1j], [0.2 + 0.1j, 0.7]])
    ref = (scipy.linalg.expm(2.5 * gen) @ rho0.reshape(-1)).reshape(2, 2)
    np.testing.assert_allclose(evolve_lindblad(rho0, h, [LOWER, SZ], [0.4, 0.1], 2.5),
                               (ref + ref.conj().T) / 2, atol=1e-12)
