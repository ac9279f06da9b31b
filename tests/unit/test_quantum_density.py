"""Robot and swarm density matrices: mixture and tensor product."""

from __future__ import annotations

import numpy as np
import pytest

from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum import (
    DEFAULT_TENSOR_MAX_BYTES,
    density_matrix,
    partial_trace,
    swarm_density,
    tensor_swarm,
    validate_density,
)

from testkit import random_states

SEEDS = [0, 1, 2]


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("seed", SEEDS)
def test_density_matrix_is_the_outer_product(seed: int) -> None:
    rng = np.random.default_rng(seed)
    psis = random_states(rng, 5, 8, normalised=False)
    rhos = density_matrix(psis)
    assert rhos.shape == (5, 8, 8)
    for psi, rho in zip(psis, rhos, strict=True):
        np.testing.assert_allclose(rho, np.outer(unit(psi), unit(psi).conj()), atol=1e-15)
    one = density_matrix(psis[0])
    assert one.shape == (8, 8)
    np.testing.assert_allclose(one, rhos[0], atol=1e-15)


def test_density_matrix_normalises_and_refuses_zero() -> None:
    np.testing.assert_allclose(density_matrix([3, 0]), [[1, 0], [0, 0]], atol=1e-15)
    with pytest.raises(InvalidStateError, match="zero norm"):
        density_matrix([0, 0, 0, 0])
    with pytest.raises(InvalidStateError, match="NaN or inf"):
        density_matrix([1, np.nan])
    with pytest.raises(InvalidStateError, match="shape"):
        density_matrix(np.ones((2, 2, 2)))


@pytest.mark.parametrize("seed", SEEDS)
def test_swarm_density_is_the_weighted_sum(seed: int) -> None:
    rng = np.random.default_rng(seed)
    psis = random_states(rng, 7, 4, normalised=False)
    w = rng.random(7)
    expected = sum(
        wi / w.sum() * np.outer(unit(p), unit(p).conj()) for wi, p in zip(w, psis, strict=True)
    )
    rho = swarm_density(psis, w)
    np.testing.assert_allclose(rho, expected, atol=1e-14)
    np.testing.assert_array_equal(rho, rho.conj().T)  # exactly Hermitian
    uniform = sum(np.outer(unit(p), unit(p).conj()) for p in psis) / 7
    np.testing.assert_allclose(swarm_density(psis), uniform, atol=1e-14)
    validate_density(rho, 1e-12)


def test_swarm_density_weights_apply_to_normalised_states() -> None:
    # a long vector does not weigh more: weights, not norms, set the mixture
    rho = swarm_density([[10, 0], [0, 1]], [1, 3])
    np.testing.assert_allclose(rho, np.diag([0.25, 0.75]), atol=1e-15)


@pytest.mark.parametrize(
    ("weights", "match"),
    [
        ([1, -1], ">= 0"),
        ([0, 0], "all zero"),
        ([1, np.nan], "NaN"),
        ([1, 2, 3], "shape"),
        ([1j, 1], "real"),
    ],
)
def test_swarm_density_bad_weights(weights: list, match: str) -> None:
    with pytest.raises(InvalidStateError, match=match):
        swarm_density([[1, 0], [0, 1]], weights)


def test_swarm_density_bad_states() -> None:
    with pytest.raises(InvalidStateError, match=r"state \[1\] has zero norm"):
        swarm_density([[1, 0], [0, 0]])
    with pytest.raises(InvalidStateError, match="NaN or inf"):
        swarm_density([[1, 0], [np.inf, 0]])
    with pytest.raises(InvalidStateError, match=r"\(N, d\)"):
        swarm_density([1, 0])


@pytest.mark.parametrize("seed", SEEDS)
def test_tensor_swarm_and_back(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rhos = np.stack([swarm_density(random_states(rng, 2, 2, normalised=False)) for _ in range(3)])
    big = tensor_swarm(rhos)
    assert big.shape == (8, 8)
    np.testing.assert_allclose(big, np.kron(np.kron(rhos[0], rhos[1]), rhos[2]), atol=1e-15)
    for i in range(3):
        np.testing.assert_allclose(partial_trace(big, [i], [2, 2, 2]), rhos[i], atol=1e-14)
    mixed_dims = tensor_swarm([rhos[0], np.eye(3) / 3])
    np.testing.assert_allclose(partial_trace(mixed_dims, [1], [2, 3]), np.eye(3) / 3, atol=1e-15)


def test_tensor_swarm_refuses_and_states_the_bytes() -> None:
    rho = np.eye(4) / 4
    assert DEFAULT_TENSOR_MAX_BYTES == 256 * 2**20
    # 10 robots of d = 4: (4**10)**2 entries of 16 bytes
    need = (4**10) ** 2 * 16
    with pytest.raises(InvalidStateError, match=f"{need} bytes") as info:
        tensor_swarm([rho] * 10)
    assert "16 TiB" in str(info.value)
    with pytest.raises(InvalidStateError, match="4096 bytes"):
        tensor_swarm([rho, rho], max_bytes=4095)
    assert tensor_swarm([rho, rho], max_bytes=4096).shape == (16, 16)


def test_tensor_swarm_validates() -> None:
    with pytest.raises(InvalidStateError, match=r"rhos\[1\]: trace"):
        tensor_swarm([np.eye(2) / 2, np.eye(2)])
    with pytest.raises(InvalidStateError, match="one or more"):
        tensor_swarm([])
