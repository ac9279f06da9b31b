"""A swarm across processes and hosts: a router, a coordinator alone, robots hosted many to
a process, and a supervisor that starts them all on one machine (docs/distributed.md).

The names are re-exported lazily, so that the `qswarm` command's error handling can use the
exit codes without loading the launcher.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "AgentsConfig": "_agents",
    "AgentsHost": "_agents",
    "AgentsReport": "_agents",
    "Child": "_supervisor",
    "CoordinatorRun": "_coordinator",
    "EXIT_CONFIG": "_errors",
    "EXIT_CONNECT": "_errors",
    "EXIT_INTERRUPTED": "_errors",
    "EXIT_OK": "_errors",
    "JoinError": "_errors",
    "LaunchConfig": "_launch",
    "MissionMismatchError": "_errors",
    "MissionParams": "_mission",
    "ROUTER_SESSIONS": "_router",
    "ResumePoint": "_coordinator",
    "Supervisor": "_supervisor",
    "default_log_dir": "_launch",
    "format_ids": "_ids",
    "launch": "_launch",
    "learn_resume_point": "_coordinator",
    "parse_ids": "_ids",
    "qswarm_command": "_supervisor",
    "router_config": "_router",
    "run_agents": "_agents",
    "run_coordinator": "_coordinator",
    "run_router": "_router",
    "split_ids": "_ids",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return list(__all__)
