"""The offline model of the A/B/C loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from coordinator import CptpParams, HybridParams, simulate, strategy_params
from qswarm_net.errors import ConfigError
from qswarm_net.paper_examples import ten_robot_states, ten_robot_target_state

from testkit import random_states


def mixture_distance_bound(psis, target, weights, g_min, k):
    """An upper bound on D_k from first principles, for any gamma_i >= g_min.

    With c = |<psi_T|psi>|, one update gives c' = ((1 - g) c + g) / ||...|| >= (1 - g) c + g
    (the norm is at most 1), so 1 - c_k <= (1 - g_min)^k (1 - c_0). Convexity of the trace
    distance and D(pure, pure) = sqrt(1 - c^2) <= sqrt(2 (1 - c)) then bound the mixture.
    """
    c0 = np.abs(psis @ target.conj())
    return float(weights @ np.sqrt(2.0 * (1.0 - g_min) ** k * (1.0 - c0)))


def test_records_cover_rounds_zero_to_iterations():
    psis, target = ten_robot_states(), ten_robot_target_state()
    recs = simulate(psis, target, "cptp", None, 7)
    assert [r.round for r in recs] == list(range(8))
    assert recs[0].predicted_distance is None
    assert recs[-1].mean_gamma is None
    assert recs[0]["trace_distance"] == recs[0].trace_distance


def test_initial_distance_is_the_swarms():
    # D(rho_swarm(0), |11><11|) of the printed vectors, normalised: 0.7298 (spec E5 note)
    recs = simulate(ten_robot_states(), ten_robot_target_state(), "hybrid", None, 0)
    assert recs[0].trace_distance == pytest.approx(0.7298, abs=5e-5)


@pytest.mark.parametrize("eta", [0.1, 0.25, 0.5])
def test_cptp_model_column_is_geometric_and_one_step_prediction_matches(eta):
    psis, target = random_states(1, 20, 8), random_states(2, 1, 8)[0]
    recs = simulate(psis, target, "cptp", CptpParams(eta=eta), 15)
    d0 = recs[0].trace_distance
    for r in recs:
        assert r.model_distance == pytest.approx((1 - eta) ** r.round * d0, rel=1e-9)
    for prev, r in itertools.pairwise(recs):
        assert r.predicted_distance == pytest.approx((1 - eta) * prev.trace_distance, rel=1e-9)


@pytest.mark.parametrize("name", ["hybrid", "cptp"])
def test_reported_distance_converges_within_the_first_principles_bound(name):
    psis, target = random_states(3, 40, 8), random_states(4, 1, 8)[0]
    params = strategy_params(name)
    g_min = params.gamma_min if name == "hybrid" else params.eta
    recs = simulate(psis, target, name, params, 40)
    w = np.full(40, 1 / 40)
    for r in recs:
        assert r.trace_distance <= mixture_distance_bound(psis, target, w, g_min, r.round) + 1e-12
    dists = [r.trace_distance for r in recs]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(dists))  # steady: never worse


def test_hybrid_converges_on_the_paper_swarm():
    recs = simulate(ten_robot_states(), ten_robot_target_state(), "hybrid", HybridParams(), 30)
    d = [r.trace_distance for r in recs]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(d))
    w = np.full(10, 0.1)
    bound = mixture_distance_bound(ten_robot_states(), ten_robot_target_state(), w, 0.05, 30)
    assert d[30] <= bound < d[0]


def test_pure_cptp_collapses_in_one_round():
    recs = simulate(ten_robot_states(), ten_robot_target_state(), "pure-cptp", None, 3)
    assert recs[1].trace_distance < 1e-12
    recs = simulate(ten_robot_states(), ten_robot_target_state(), "pure-cptp", None, 30,
                    tolerance=1e-3)
    assert len(recs) == 2  # stopped at round 1, as the coordinator would


def test_weights_change_the_mixture():
    psis = np.array([[1, 0, 0, 0], [0, 0, 0, 1]], dtype=complex)
    target = np.array([0, 0, 0, 1], dtype=complex)
    # D(w0 |00><00| + w1 |11><11|, |11><11|) = w0
    assert simulate(psis, target, "cptp", None, 0)[0].trace_distance == pytest.approx(0.5)
    weighted = simulate(psis, target, "cptp", None, 0, weights=[3, 1])
    assert weighted[0].trace_distance == pytest.approx(0.75)


def test_params_of_another_strategy_are_refused():
    with pytest.raises(ConfigError) as err:
        simulate(ten_robot_states(), ten_robot_target_state(), "hybrid", CptpParams(), 3)
    assert err.value.field == "params"
    with pytest.raises(ConfigError) as err:
        simulate(ten_robot_states(), ten_robot_target_state(), "cptp", None, -1)
    assert err.value.field == "iterations"
