"""A swarm: its mission, the one assembly that turns a mission into nodes, and the two runners
that run it (one process: `qswarm run`; processes and hosts: `qswarm launch`, with the router,
channel, coordinator and agents processes it supervises)."""

from qswarm_net.swarm._agents import (
    AgentsConfig,
    AgentsHost,
    AgentsReport,
    run_agents,
)
from qswarm_net.swarm._announcement import (
    MissionParams,
)
from qswarm_net.swarm._config import SwarmConfig, ring_neighbours
from qswarm_net.swarm._coordinator import (
    CoordinatorRun,
    ResumePoint,
    learn_resume_point,
    run_coordinator,
)
from qswarm_net.swarm._errors import (
    JoinError,
    MissionMismatchError,
)
from qswarm_net.swarm._ids import (
    format_ids,
    parse_ids,
    split_ids,
)
from qswarm_net.swarm._launch import (
    LaunchConfig,
    default_log_dir,
    launch,
)
from qswarm_net.swarm._local import COORDINATOR_ID, Swarm, open_swarm, run_swarm
from qswarm_net.swarm._result import SwarmResult, complex_rows
from qswarm_net.swarm._router import (
    ROUTER_SESSIONS,
    router_config,
    run_router,
)
from qswarm_net.swarm._supervisor import (
    Child,
    Supervisor,
    qswarm_command,
)

__all__ = [
    "COORDINATOR_ID",
    "ROUTER_SESSIONS",
    "AgentsConfig",
    "AgentsHost",
    "AgentsReport",
    "Child",
    "CoordinatorRun",
    "JoinError",
    "LaunchConfig",
    "MissionMismatchError",
    "MissionParams",
    "ResumePoint",
    "Supervisor",
    "Swarm",
    "SwarmConfig",
    "SwarmResult",
    "complex_rows",
    "default_log_dir",
    "format_ids",
    "launch",
    "learn_resume_point",
    "open_swarm",
    "parse_ids",
    "qswarm_command",
    "ring_neighbours",
    "router_config",
    "run_agents",
    "run_coordinator",
    "run_router",
    "run_swarm",
    "split_ids",
]
