"""Estimating the evolution between two snapshots."""

from __future__ import annotations

import numpy as np
import pytest

from qswarm_net.errors import ConfigError, InvalidStateError
from qswarm_net.quantum import ESTIMATION_METHODS, estimate_evolution

from testkit import random_rho

SEEDS = [0, 1, 2]
# The paper's 2-D example (E4), printed matrices.
RHO0 = np.array([[0.75, 0, 0, 0.25], [0] * 4, [0] * 4, [0.25, 0, 0, 0.25]])
RHO1 = np.array([[0.15, 0, 0, 0.35], [0] * 4, [0] * 4, [0.35, 0, 0, 0.85]])


def tdist(a: np.ndarray, b: np.ndarray) -> float:
    return 0.5 * float(np.abs(np.linalg.eigvalsh(a - b)).sum())


def haar(rng: np.random.Generator, d: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(d, d)) + 1j * rng.normal(size=(d, d)))
    return q * (np.diag(r) / abs(np.diag(r)))


def test_methods() -> None:
    assert ESTIMATION_METHODS == ("paper-svd", "unitary-align", "linear-fit")
    with pytest.raises(ConfigError, match="paper-svd, unitary-align, linear-fit") as info:
        estimate_evolution(RHO0, RHO1, "magic")
    assert info.value.field == "method"


def test_paper_svd_on_the_papers_example() -> None:
    # The paper's formula, literally: O = U' (V'^dag)^-1 V U^dag, applied as O rho0.
    u, _, vh = np.linalg.svd(RHO0)
    u1, _, vh1 = np.linalg.svd(RHO1)
    o = u1 @ np.linalg.inv(vh1) @ vh.conj().T @ u.conj().T
    image = o @ RHO0
    est = estimate_evolution(RHO0, RHO1, "paper-svd")
    np.testing.assert_allclose(est.operator, o, atol=1e-12)
    np.testing.assert_allclose(est.apply(RHO0), image, atol=1e-12)
    np.testing.assert_allclose(est.mapped, (image + image.conj().T) / 2, atol=1e-12)
    assert est.frobenius == pytest.approx(np.linalg.norm(image - RHO1), abs=1e-12)
    assert est.residual == pytest.approx(tdist((image + image.conj().T) / 2, RHO1), abs=1e-12)
    # algorithm.md section 4: 1.16, 0.76 against 0.61 for no evolution at all
    assert round(est.frobenius, 2) == 1.16
    assert round(est.residual, 2) == 0.76
    assert round(tdist(RHO0, RHO1), 2) == 0.61


@pytest.mark.parametrize("seed", SEEDS)
def test_paper_svd_fails_for_every_choice_of_null_space(seed: int) -> None:
    # rho0, rho1 are rank 2: an SVD may pick any orthonormal basis of the null spaces, and
    # any phases on the support. With every such choice, O rho0 stays farther from rho1
    # than rho0 itself.
    rng = np.random.default_rng(seed)

    def some_svd(rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w, v = np.linalg.eigh(rho)
        v = v[:, ::-1]
        support = v[:, :2] * np.exp(1j * rng.uniform(0, 2 * np.pi, 2))
        left = np.hstack([support, v[:, 2:] @ haar(rng, 2)])
        right = np.hstack([support, v[:, 2:] @ haar(rng, 2)])
        np.testing.assert_allclose(left @ np.diag(w[::-1]) @ right.conj().T, rho, atol=1e-12)
        return left, right.conj().T

    d0 = tdist(RHO0, RHO1)
    for _ in range(50):
        u, vh = some_svd(RHO0)
        u1, vh1 = some_svd(RHO1)
        image = u1 @ np.linalg.inv(vh1) @ vh.conj().T @ u.conj().T @ RHO0
        assert np.linalg.norm(image - RHO1) > 1.1
        assert tdist((image + image.conj().T) / 2, RHO1) > d0


def test_unitary_align_on_the_papers_example() -> None:
    est = estimate_evolution(RHO0, RHO1, "unitary-align")
    l0 = np.sort(np.linalg.eigvalsh(RHO0))
    l1 = np.sort(np.linalg.eigvalsh(RHO1))
    assert est.residual == pytest.approx(0.5 * np.abs(l0 - l1).sum(), abs=1e-12)
    u = est.operator
    np.testing.assert_allclose(u @ u.conj().T, np.eye(4), atol=1e-12)
    assert est.residual < tdist(RHO0, RHO1)


@pytest.mark.parametrize("seed", SEEDS)
def test_unitary_align_is_the_best_unitary(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rho0, rho1 = random_rho(rng, 4), random_rho(rng, 4, rank=2)
    est = estimate_evolution(rho0, rho1, "unitary-align")
    l0 = np.sort(np.linalg.eigvalsh(rho0))
    l1 = np.sort(np.linalg.eigvalsh(rho1))
    assert est.residual == pytest.approx(0.5 * np.abs(l0 - l1).sum(), abs=1e-12)
    for _ in range(200):  # Mirsky: no unitary gets closer
        v = haar(rng, 4)
        assert tdist(v @ rho0 @ v.conj().T, rho1) >= est.residual - 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_unitary_align_recovers_an_isospectral_pair(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rho0 = random_rho(rng, 8)
    v = haar(rng, 8)
    rho1 = v @ rho0 @ v.conj().T
    est = estimate_evolution(rho0, rho1, "unitary-align")
    assert est.residual < 1e-12
    np.testing.assert_allclose(est.apply(rho0), rho1, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_linear_fit_recovers_a_channel(seed: int) -> None:
    # A random CPTP map from Kraus operators: its row-major superoperator is
    # sum_k K (x) K^*, and d^2 = 4 generic input states pin it down.
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(6, 2)) + 1j * rng.normal(size=(6, 2))
    q, _ = np.linalg.qr(g)  # isometry (6, 2): three Kraus operators of a qubit channel
    kraus = q.reshape(3, 2, 2)
    superop = sum(np.kron(k, k.conj()) for k in kraus)
    inputs = np.stack([random_rho(rng, 2) for _ in range(6)])
    outputs = np.stack([sum(k @ r @ k.conj().T for k in kraus) for r in inputs])
    est = estimate_evolution(list(inputs), list(outputs), "linear-fit")
    np.testing.assert_allclose(est.operator, superop, atol=1e-10)
    assert est.residual < 1e-12
    assert est.mapped.shape == (6, 2, 2)
    fresh = random_rho(rng, 2)
    np.testing.assert_allclose(
        est.apply(fresh), sum(k @ fresh @ k.conj().T for k in kraus), atol=1e-10
    )


def test_linear_fit_single_pair_is_exact() -> None:
    est = estimate_evolution(RHO0, RHO1, "linear-fit")
    assert est.operator.shape == (16, 16)
    assert est.mapped.shape == (4, 4)
    assert est.residual < 1e-12


def test_bad_inputs() -> None:
    with pytest.raises(InvalidStateError, match="rho1: trace"):
        estimate_evolution(RHO0, 2 * RHO1)
    with pytest.raises(InvalidStateError, match="shapes differ"):
        estimate_evolution(RHO0, np.eye(2) / 2)
    with pytest.raises(InvalidStateError, match="one \\(d, d\\) pair"):
        estimate_evolution([RHO0, RHO0], [RHO1, RHO1], "paper-svd")
