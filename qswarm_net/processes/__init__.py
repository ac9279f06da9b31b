"""A swarm across processes and hosts: a router, a coordinator alone, robots hosted many to
a process, and a supervisor that starts them all on one machine (docs/distributed.md)."""

from qswarm_net.processes._agents import (
    AgentsConfig,
    AgentsHost,
    AgentsReport,
    run_agents,
)
from qswarm_net.processes._coordinator import (
    CoordinatorRun,
    ResumePoint,
    learn_resume_point,
    run_coordinator,
)
from qswarm_net.processes._errors import (
    EXIT_CONFIG,
    EXIT_CONNECT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    JoinError,
    MissionMismatchError,
)
from qswarm_net.processes._ids import (
    format_ids,
    parse_ids,
    split_ids,
)
from qswarm_net.processes._launch import (
    LaunchConfig,
    default_log_dir,
    launch,
)
from qswarm_net.processes._mission import (
    MissionParams,
)
from qswarm_net.processes._router import (
    ROUTER_SESSIONS,
    router_config,
    run_router,
)
from qswarm_net.processes._supervisor import (
    Child,
    Supervisor,
    qswarm_command,
)

__all__ = [
    "EXIT_CONFIG",
    "EXIT_CONNECT",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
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
    "default_log_dir",
    "format_ids",
    "launch",
    "learn_resume_point",
    "parse_ids",
    "qswarm_command",
    "router_config",
    "run_agents",
    "run_coordinator",
    "run_router",
    "split_ids",
]
