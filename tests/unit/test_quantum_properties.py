"""Invariants of the density-matrix core, checked with hypothesis."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qswarm_net.quantum import fidelity, swarm_density, trace_distance, validate_density

from testkit import random_rho

# Deterministic and modest: the whole module runs in a few seconds.
PROPERTIES = settings(
    max_examples=60,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
DIMS = st.sampled_from([2, 4, 8])


@st.composite
def densities(draw: st.DrawFn, d: int) -> np.ndarray:
    return random_rho(draw(st.integers(0, 2**32 - 1)), d, draw(st.integers(1, d)), uneven=True)


@PROPERTIES
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    d=DIMS,
    scale=st.floats(1e-3, 1e3),
    zero_some=st.booleans(),
)
def test_swarm_density_is_a_density_matrix(
    seed: int, n: int, d: int, scale: float, zero_some: bool
) -> None:
    rng = np.random.default_rng(seed)
    psis = scale * (rng.normal(size=(n, d)) + 1j * rng.normal(size=(n, d)))
    w = rng.random(n)
    if zero_some:
        w[rng.random(n) < 0.5] = 0.0
    w[0] += 0.1  # at least one weight > 0
    rho = swarm_density(psis, w)
    validate_density(rho, 1e-12)
    assert np.linalg.matrix_rank(rho, tol=1e-10) <= min(n, d)


@PROPERTIES
@given(data=st.data(), d=DIMS)
def test_trace_distance_is_a_bounded_metric(data: st.DataObject, d: int) -> None:
    a, b, c = (data.draw(densities(d)) for _ in range(3))
    dab = trace_distance(a, b)
    assert 0.0 <= dab <= 1.0 + 1e-12
    assert dab == trace_distance(b, a) or abs(dab - trace_distance(b, a)) < 1e-14
    assert trace_distance(a, a) < 1e-14
    assert dab <= trace_distance(a, c) + trace_distance(c, b) + 1e-12


@PROPERTIES
@given(data=st.data(), d=DIMS)
def test_fidelity_is_symmetric_and_bounded(data: st.DataObject, d: int) -> None:
    a, b = data.draw(densities(d)), data.draw(densities(d))
    fab = fidelity(a, b)
    assert 0.0 <= fab <= 1.0
    assert abs(fab - fidelity(b, a)) < 1e-10
    assert abs(fidelity(a, a) - 1.0) < 1e-10
    # Fuchs-van de Graaf: 1 - sqrt(F) <= D <= sqrt(1 - F)
    dist = trace_distance(a, b)
    assert 1 - np.sqrt(fab) <= dist + 1e-10
    assert dist <= np.sqrt(max(1 - fab, 0.0)) + 1e-7
