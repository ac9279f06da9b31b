"""A strategy of your own: the CPTP strategy with a gamma rule that favours the robots
farthest from the target.

    qswarm run --robots 10 --strategy examples/my_strategy.py:Laggards

A strategy subclasses one of the built-in strategies' parameters
(`qswarm_net.strategies`: HybridParams, CptpParams, PureCptpParams): the base decides the
robots' motion rule, and the subclass overrides the coordinator's rules it changes,
`gammas`, `predict` or `cloud_sigma` (docs/algorithm.md). Its fields are its parameters,
set with `--strategy-params NAME=VALUE` or a `[strategy_params]` table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qswarm_net.strategies import CptpParams


@dataclass(frozen=True, slots=True)
class Laggards(CptpParams):
    """gamma_i = eta * (1 - F_i) ** sharpness: a robot already near the target state
    (fidelity F_i near 1) is left alone, the ones far from it are pulled hard."""

    sharpness: float = 0.5

    def gammas(self, fidelities, distance):  # a function of (F_i, D_k) alone: LOCAL_GAMMA
        pull = np.clip(1.0 - np.asarray(fidelities, dtype=np.float64), 0.0, 1.0)
        return np.clip(self.eta * pull ** self.sharpness, 0.0, 1.0)
