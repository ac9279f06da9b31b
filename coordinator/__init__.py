"""The global node: membership, rounds, rho_swarm, gamma_i and the three strategies.

Also the offline model of the loop, `simulate`.
"""

from coordinator.admission import Admission
from coordinator.config import CoordinatorConfig
from coordinator.coordinator import MEMBERSHIP, REJECTED_INPUT, Coordinator, CoordinatorResult
from coordinator.frames import GatewayTiming, gateway_timing
from coordinator.gateway import GATEWAY_REFUSED, Gateway, GatewayConfig, gateway_id
from coordinator.history import KEPT_FIRST, KEPT_LAST, RoundHistory
from coordinator.partials import PARTIAL_REFUSED
from coordinator.rounds import (
    DEADLINE_MARGIN,
    ReportTable,
    RoundRecord,
    relay_leg,
    round_deadline,
)
from coordinator.simulate import SimulatedRound, simulate
from coordinator.state import StateSnapshot, decode_state, encode_state
from coordinator.target import estimate_target, target_state
from coordinator.tasks import TaskBook, TaskTally
from qswarm_net.strategies import (
    STRATEGIES,
    CptpParams,
    HybridParams,
    MotionParams,
    PureCptpParams,
    StrategyParams,
    strategy_params,
)

__all__ = [
    "DEADLINE_MARGIN",
    "GATEWAY_REFUSED",
    "KEPT_FIRST",
    "KEPT_LAST",
    "MEMBERSHIP",
    "PARTIAL_REFUSED",
    "REJECTED_INPUT",
    "STRATEGIES",
    "Admission",
    "Coordinator",
    "CoordinatorConfig",
    "CoordinatorResult",
    "CptpParams",
    "Gateway",
    "GatewayConfig",
    "GatewayTiming",
    "HybridParams",
    "MotionParams",
    "PureCptpParams",
    "ReportTable",
    "RoundHistory",
    "RoundRecord",
    "SimulatedRound",
    "StateSnapshot",
    "StrategyParams",
    "TaskBook",
    "TaskTally",
    "decode_state",
    "encode_state",
    "estimate_target",
    "gateway_id",
    "gateway_timing",
    "relay_leg",
    "round_deadline",
    "simulate",
    "strategy_params",
    "target_state",
]
