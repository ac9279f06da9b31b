"""The offline model: the whole A/B/C loop of one strategy, without a network."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from coordinator.planning import plan_round
from qswarm_net.errors import ConfigError
from qswarm_net.quantum import (
    mix_states,
    normalized_states,
    swarm_density,
    swarm_weights,
    trace_distance,
)
from qswarm_net.strategies import StrategyParams, strategy_params

__all__ = ["SimulatedRound", "simulate"]


@dataclass(frozen=True, slots=True)
class SimulatedRound:
    """One round of the offline model.

    round: k (0 = the initial state). trace_distance: D_k of rho_swarm built from the
    robots' states, as the coordinator would see it. predicted_distance: D of the model's
    one-step prediction made at round k - 1 from the reported rho (None at round 0).
    model_distance: D of the model iterated on its own from rho_swarm(0).
    mean_gamma: the weight-averaged gamma sent this round (None in the last round, which
    sends none). Items are also readable as `record["trace_distance"]`.
    """

    round: int
    trace_distance: float
    predicted_distance: float | None
    model_distance: float
    mean_gamma: float | None

    def __getitem__(self, name: str) -> Any:
        return getattr(self, name)

    def as_dict(self) -> dict[str, Any]:
        """The record as a plain dict."""
        return asdict(self)


def simulate(
    psis: ArrayLike,
    target_psi: ArrayLike,
    strategy: str,
    params: StrategyParams | None = None,
    iterations: int = 30,
    weights: ArrayLike | None = None,
    *,
    tolerance: float = 0.0,
) -> list[SimulatedRound]:
    """Run `iterations` rounds of `strategy` on robots starting at `psis` (N, d).

    Each round: rho_swarm = swarm_density(psis, weights), then the coordinator's own
    `plan_round` (D_k, F_i = |<psi_T|psi_i>|^2, gamma_i = params.gammas(F, D_k), the model
    rate and prediction), then every robot applies `mix_states` (the robots' own update).
    Returns rounds 0..iterations (fewer when D_k < tolerance stops it early, as the
    coordinator does). `params` defaults to the
    strategy's defaults. Raises ConfigError for an unknown strategy, params of another
    strategy or a bad iteration count; InvalidStateError for bad states or weights.
    """
    if params is None:
        params = strategy_params(strategy)
    elif type(params) is not type(strategy_params(strategy)):
        raise ConfigError(
            "params", f"{type(params).__name__} are not the parameters of {strategy!r}"
        )
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise ConfigError("iterations", f"{iterations!r} is not a whole number >= 0")
    states = normalized_states(psis, "psis", ndims=(2,))
    target = normalized_states(target_psi, "target_psi", ndims=(1,))
    w = swarm_weights(weights, states.shape[0])
    rho_t = np.outer(target, target.conj())

    records: list[SimulatedRound] = []
    predicted: float | None = None
    model_rho = swarm_density(states, w)
    for k in range(iterations + 1):
        rho = swarm_density(states, w)
        plan = plan_round(params, rho, rho_t, target, states, weights=w)
        model = float(trace_distance(model_rho, rho_t))
        if k == iterations or plan.distance < tolerance:
            records.append(SimulatedRound(k, plan.distance, predicted, model, None))
            break
        records.append(SimulatedRound(k, plan.distance, predicted, model, plan.rate))
        predicted = plan.predicted
        model_rho = params.predict(model_rho, rho_t, rate=plan.rate)
        states = mix_states(states, plan.gammas, target)
    return records
