"""The three strategies: gamma rules, model predictions, the cloud, the per-robot update."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qswarm_net.errors import ConfigError, InvalidStateError
from qswarm_net.quantum import dephasing_jumps, mix_states, trace_distance, validate_density
from qswarm_net.strategies import (
    STRATEGIES,
    CptpParams,
    HybridParams,
    MotionParams,
    PureCptpParams,
    strategy_params,
)

from testkit import random_rho, random_states

unit = st.floats(0.0, 1.0, allow_nan=False)


def pure(psi: np.ndarray) -> np.ndarray:
    return np.outer(psi, psi.conj())


# -- parameters -------------------------------------------------------------------------


def test_names_and_classes():
    assert STRATEGIES == ("hybrid", "cptp", "pure-cptp")
    assert type(strategy_params("hybrid")) is HybridParams
    assert type(strategy_params("cptp")) is CptpParams
    assert type(strategy_params("pure-cptp")) is PureCptpParams


def test_unknown_strategy_names_the_field_and_the_allowed_names():
    with pytest.raises(ConfigError) as err:
        strategy_params("quantum-magic")
    assert err.value.field == "strategy"
    for name in STRATEGIES:
        assert name in err.value.reason


def test_unknown_parameter_names_itself_and_the_allowed_ones():
    with pytest.raises(ConfigError) as err:
        strategy_params("cptp", kappa=2.0)
    assert err.value.field == "kappa"
    assert "eta" in err.value.reason and "beta" in err.value.reason


@pytest.mark.parametrize(
    ("name", "field", "value"),
    [
        ("cptp", "eta", 1.5),
        ("cptp", "eta", -0.1),
        ("pure-cptp", "beta", 2.0),
        ("hybrid", "gamma_max", 0.99),  # + 3 * noise_rate > 1: not positive
        ("hybrid", "gamma_min", 0.9),  # above gamma_max
        ("hybrid", "sigma_0", 0.0),
        ("hybrid", "kappa", float("nan")),
        ("hybrid", "alpha", "fast"),
    ],
)
def test_bad_values_name_their_field(name, field, value):
    with pytest.raises(ConfigError) as err:
        strategy_params(name, **{field: value})
    assert err.value.field == field


def test_every_parameter_is_defaulted_and_documented():
    import ast
    import inspect

    import qswarm_net.strategies as module

    tree = ast.parse(inspect.getsource(module))
    for cls in (HybridParams, CptpParams, PureCptpParams, MotionParams):
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
        body = node.body
        documented = {
            body[i].target.id
            for i in range(len(body) - 1)
            if isinstance(body[i], ast.AnnAssign)
            and isinstance(body[i + 1], ast.Expr)
            and isinstance(body[i + 1].value, ast.Constant)
        }
        fields = {f for f in cls.__dataclass_fields__}
        assert fields <= documented | {"NAME"}, fields - documented
    for name in STRATEGIES:
        strategy_params(name)  # every field has a default


def test_motion_params_for_the_robots():
    assert strategy_params("hybrid").motion == MotionParams(0.5, 0.2)
    assert strategy_params("cptp").motion == MotionParams(0.25)
    assert strategy_params("pure-cptp").motion == MotionParams(1.0)
    assert strategy_params("cptp", beta=0.7).motion.beta == 0.7
    with pytest.raises(ConfigError) as err:
        MotionParams(1.5)
    assert err.value.field == "beta"


# -- gamma rules ------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.lists(unit, min_size=1, max_size=50), unit, st.floats(0.0, 5.0), unit, unit)
def test_hybrid_gammas_stay_in_bounds(fids, distance, kappa, g_lo, g_hi):
    lo, hi = sorted((g_lo * 0.97, g_hi * 0.97))
    p = HybridParams(kappa=kappa, gamma_min=lo, gamma_max=hi)
    g = p.gammas(np.array(fids), distance)
    assert g.shape == (len(fids),)
    assert np.all(g >= lo - 1e-15) and np.all(g <= hi + 1e-15)


def test_hybrid_gamma_formula_by_hand():
    p = HybridParams(gamma_min=0.05, gamma_max=0.5, kappa=1.0)
    # 0.05 + 1 * (1 - 0.5) * 0.4 = 0.25; 0.05 + (1 - 1) * 0.4 = 0.05;
    # 0.05 + 1 * 0.9 -> 0.5 (clipped)
    np.testing.assert_allclose(p.gammas([0.5, 1.0, 0.0], 0.4), [0.25, 0.05, 0.45])
    np.testing.assert_allclose(p.gammas([0.0], 0.9), [0.5])
    # larger when the fidelity is lower or the distance higher
    assert p.gammas([0.2], 0.3)[0] > p.gammas([0.6], 0.3)[0]
    assert p.gammas([0.2], 0.6)[0] > p.gammas([0.2], 0.3)[0]


@pytest.mark.parametrize("cls", [CptpParams, PureCptpParams])
def test_cptp_gammas_are_eta_for_everyone(cls):
    p = cls(eta=0.3)
    np.testing.assert_array_equal(p.gammas(np.linspace(0, 1, 7), 0.8), np.full(7, 0.3))


def test_cloud_sigma_shrinks_with_the_distance_and_has_a_floor():
    for name in STRATEGIES:
        p = strategy_params(name, sigma_0=3.0, sigma_min=0.1)
        assert p.cloud_sigma(0.5) == pytest.approx(1.5)
        assert p.cloud_sigma(0.0) == pytest.approx(0.1)
        np.testing.assert_allclose(p.cloud_sigma(np.array([1.0, 0.01])), [3.0, 0.1])


# -- model predictions ------------------------------------------------------------------


@pytest.mark.parametrize("cls", [CptpParams, PureCptpParams])
@pytest.mark.parametrize("eta", [0.1, 0.25, 0.6])
def test_cptp_model_decays_geometrically_exactly(cls, eta):
    rng = np.random.default_rng(11)
    rho_t = pure(random_states(rng, 1, 8)[0])
    rho = random_rho(rng, 8)
    p = cls(eta=eta)
    d0 = trace_distance(rho, rho_t)
    for k in range(1, 31):
        rho = p.predict(rho, rho_t)
        assert trace_distance(rho, rho_t) == pytest.approx((1 - eta) ** k * d0, rel=1e-9, abs=1e-14)


def test_pure_cptp_with_eta_one_reaches_the_target_in_one_step():
    rng = np.random.default_rng(5)
    target = random_states(rng, 1, 4)[0]
    p = PureCptpParams()  # eta = beta = 1 by default
    assert p.eta == 1.0 and p.beta == 1.0
    projected = p.predict(random_rho(rng, 4), pure(target))
    np.testing.assert_allclose(projected, pure(target), atol=1e-15)
    # ... and on the robots: one update puts every robot on the target ray
    psis = random_states(rng, 12, 4)
    mixed = mix_states(psis, p.gammas(np.zeros(12), 0.7), target)
    np.testing.assert_allclose(np.abs(mixed @ target.conj()), 1.0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.sampled_from([4, 8]), unit,
       st.sampled_from(["hybrid", "cptp", "pure-cptp"]))
def test_predictions_stay_valid_density_matrices(seed, d, rate, name):
    rng = np.random.default_rng(seed)
    rho = random_rho(rng, d, rank=int(rng.integers(1, d + 1)))
    rho_t = pure(random_states(rng, 1, d)[0])
    if name == "hybrid":  # the most aggressive allowed corner: gamma_max + 3 noise = 1
        p = HybridParams(noise_rate=0.1, gamma_max=0.7, gamma_min=0.0)
    else:
        p = strategy_params(name, eta=float(rng.uniform()))
    out = p.predict(rho, rho_t, rate=rate)
    validate_density(out)
    assert np.linalg.eigvalsh(out).min() >= -1e-12


def test_hybrid_dephasing_shrinks_each_coherence_by_its_hamming_distance():
    # rho + r sum_q (Z_q rho Z_q - rho): element (i, j) gets the factor 1 - 2 r |i xor j|.
    rng = np.random.default_rng(3)
    rho = random_rho(rng, 8)
    r = 0.04
    p = HybridParams(alpha=0.0, noise_rate=r)
    out = p.predict(rho, rho, rate=None)
    i, j = np.indices((8, 8))
    hamming = np.vectorize(lambda a: bin(a).count("1"))(i ^ j)
    np.testing.assert_allclose(out, rho * (1 - 2 * r * hamming), atol=1e-15)


def test_hybrid_relaxation_without_noise_is_the_convex_map():
    rng = np.random.default_rng(8)
    rho, rho_t = random_rho(rng, 4), pure(random_states(rng, 1, 4)[0])
    fixed = HybridParams(alpha=0.3, noise_rate=0.0)
    np.testing.assert_allclose(fixed.predict(rho, rho_t, rate=0.9), 0.7 * rho + 0.3 * rho_t,
                               atol=1e-15)
    adaptive = HybridParams(noise_rate=0.0)  # alpha None: the round's mean gamma
    np.testing.assert_allclose(adaptive.predict(rho, rho_t, rate=0.2), 0.8 * rho + 0.2 * rho_t,
                               atol=1e-15)


def test_dephasing_jumps_are_z_on_each_qubit_most_significant_first():
    z, eye = np.diag([1.0, -1.0]), np.eye(2)
    ops = dephasing_jumps(4)
    np.testing.assert_array_equal(ops[0], np.kron(z, eye))
    np.testing.assert_array_equal(ops[1], np.kron(eye, z))
    with pytest.raises(InvalidStateError):
        dephasing_jumps(6)


# -- the per-robot update -------------------------------------------------------------------


def test_mix_states_is_the_literal_formula_for_non_negative_overlaps():
    rng = np.random.default_rng(21)
    psis = np.abs(random_states(rng, 9, 8))
    target = np.abs(random_states(rng, 1, 8)[0])
    gammas = rng.uniform(size=9)
    expected = psis + gammas[:, None] * (target - psis)
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(mix_states(psis, gammas, target), expected, atol=1e-14)


def test_mix_states_one_state_and_the_edges():
    target = np.array([0, 0, 0, 1], dtype=complex)
    psi = np.array([0.5, 0.5, 0.5, 0.5], dtype=complex)
    np.testing.assert_allclose(mix_states(psi, 0.0, target), psi)
    np.testing.assert_allclose(mix_states(psi, 1.0, target), target)
    half = mix_states(psi, 0.5, target)
    assert half.shape == (4,)
    np.testing.assert_allclose(half, np.array([1, 1, 1, 3]) / np.sqrt(12))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31), st.floats(0, 2 * np.pi), unit)
def test_mix_states_depends_only_on_the_ray(seed, theta, gamma):
    rng = np.random.default_rng(seed)
    psis = random_states(rng, 5, 4)
    target = random_states(rng, 1, 4)[0]
    a = mix_states(psis, gamma, target)
    b = mix_states(np.exp(1j * theta) * psis, gamma, target)
    np.testing.assert_allclose(b, np.exp(1j * theta) * a, atol=1e-12)
    # a global phase on the target changes nothing physical either
    c = mix_states(psis, gamma, np.exp(1j * theta) * target)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", a.conj(), c)), 1.0, atol=1e-12)
    # and the fidelity to the target never drops
    f0 = np.abs(psis @ target.conj()) ** 2
    f1 = np.abs(a @ target.conj()) ** 2
    assert np.all(f1 >= f0 - 1e-12)


def test_mix_states_of_the_negated_target_stays_put():
    target = np.array([0, 0, 0, 1], dtype=complex)
    np.testing.assert_allclose(mix_states(-target, 0.5, target), -target)


def test_mix_states_refuses_bad_input():
    target = np.array([1, 0, 0, 0], dtype=complex)
    with pytest.raises(InvalidStateError):
        mix_states(np.zeros((2, 4)), 0.5, target)
    with pytest.raises(InvalidStateError):
        mix_states(np.eye(4), 1.5, target)
    with pytest.raises(InvalidStateError):
        mix_states(np.eye(4), [0.5, 0.5], target)
    with pytest.raises(InvalidStateError):
        mix_states(np.eye(8)[:2], 0.5, target)
