"""Partial trace over any subsystem dimensions, and single-qubit marginals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum import marginal, partial_trace

from testkit import random_rho

SEEDS = [0, 1, 2]


def reference_partial_trace(rho: np.ndarray, keep: list[int], dims: list[int]) -> np.ndarray:
    """The definition, one matrix element at a time (subsystems kept in the order of keep)."""
    n = len(dims)
    traced = [k for k in range(n) if k not in keep]
    kept_dims = [dims[k] for k in keep]
    dk = int(np.prod(kept_dims)) if keep else 1
    out = np.zeros((dk, dk), dtype=complex)

    def index(digits: dict[int, int]) -> int:
        i = 0
        for k in range(n):
            i = i * dims[k] + digits[k]
        return i

    for r_idx, row in enumerate(itertools.product(*[range(d) for d in kept_dims])):
        for c_idx, col in enumerate(itertools.product(*[range(d) for d in kept_dims])):
            total = 0j
            for env in itertools.product(*[range(dims[k]) for k in traced]):
                ri = dict(zip(keep, row, strict=True)) | dict(zip(traced, env, strict=True))
                ci = dict(zip(keep, col, strict=True)) | dict(zip(traced, env, strict=True))
                total += rho[index(ri), index(ci)]
            out[r_idx, c_idx] = total
    return out


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(
    ("dims", "keep"),
    [([3, 2, 3], [1]), ([3, 2, 3], [0, 2]), ([3, 2, 3], [2, 0]), ([2, 5], [0]), ([4, 3], [1])],
)
def test_matches_the_definition(seed: int, dims: list[int], keep: list[int]) -> None:
    rho = random_rho(np.random.default_rng(seed), int(np.prod(dims)))
    np.testing.assert_allclose(
        partial_trace(rho, keep, dims), reference_partial_trace(rho, keep, dims), atol=1e-14
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_product_states_and_ordering(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b, c = random_rho(rng, 3), random_rho(rng, 2), random_rho(rng, 3)
    abc = np.kron(np.kron(a, b), c)
    np.testing.assert_allclose(partial_trace(abc, [1], [3, 2, 3]), b, atol=1e-14)
    np.testing.assert_allclose(partial_trace(abc, [0, 2], [3, 2, 3]), np.kron(a, c), atol=1e-14)
    np.testing.assert_allclose(partial_trace(abc, [2, 0], [3, 2, 3]), np.kron(c, a), atol=1e-14)
    np.testing.assert_allclose(partial_trace(abc, [], [3, 2, 3]), [[1.0]], atol=1e-14)
    np.testing.assert_allclose(partial_trace(abc, [0, 1, 2], [3, 2, 3]), abc, atol=1e-15)


def test_bell_state_reduces_to_maximally_mixed() -> None:
    bell = np.zeros(4)
    bell[[0, 3]] = 2**-0.5
    rho = np.outer(bell, bell)
    np.testing.assert_allclose(partial_trace(rho, [0], [2, 2]), np.eye(2) / 2, atol=1e-15)
    np.testing.assert_allclose(partial_trace(rho, [1], [2, 2]), np.eye(2) / 2, atol=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
def test_stack(seed: int) -> None:
    rng = np.random.default_rng(seed)
    stack = np.stack([random_rho(rng, 6) for _ in range(4)])
    out = partial_trace(stack, [1], [2, 3])
    assert out.shape == (4, 3, 3)
    for rho, red in zip(stack, out, strict=True):
        np.testing.assert_allclose(red, reference_partial_trace(rho, [1], [2, 3]), atol=1e-14)


@pytest.mark.parametrize(
    ("keep", "dims", "match"),
    [
        ([0], [2, 3], "does not match"),
        ([2], [2, 2], "keep"),
        ([0, 0], [2, 2], "distinct"),
        ([0], [0, 4], "positive"),
    ],
)
def test_bad_arguments(keep: list[int], dims: list[int], match: str) -> None:
    with pytest.raises(InvalidStateError, match=match):
        partial_trace(np.eye(4) / 4, keep, dims)


def test_not_square() -> None:
    with pytest.raises(InvalidStateError, match="square"):
        partial_trace(np.ones((2, 4)), [0], [2])


@pytest.mark.parametrize("seed", SEEDS)
def test_marginal(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rho = random_rho(rng, 8)
    diag = np.diag(rho).real
    for q in range(3):
        # the bit of qubit q in basis index i (qubit 0 most significant)
        expected = sum(diag[i] for i in range(8) if (i >> (2 - q)) & 1)
        assert marginal(rho, q) == pytest.approx(expected, abs=1e-15)
        reduced = partial_trace(rho, [q], [2, 2, 2])
        assert marginal(rho, q) == pytest.approx(reduced[1, 1].real, abs=1e-15)
    stack = np.stack([rho, np.eye(8) / 8])
    np.testing.assert_allclose(marginal(stack, 0), [marginal(rho, 0), 0.5], atol=1e-15)


def test_marginal_errors() -> None:
    with pytest.raises(InvalidStateError, match="qubit"):
        marginal(np.eye(4) / 4, 2)
    with pytest.raises(InvalidStateError, match="power of two"):
        marginal(np.eye(3) / 3, 0)
