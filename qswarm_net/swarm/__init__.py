"""A swarm: its mission, the one assembly that turns a mission into nodes, and the two runners
that run it (one process: `qswarm run`; processes and hosts: `qswarm launch`, with the router,
channel, coordinator and agents processes it supervises)."""

from qswarm_net.swarm._agents import (
    AgentsConfig,
    AgentsHost,
    AgentsReport,
    run_agents,
)
from qswarm_net.swarm._announcement import Announcement
from qswarm_net.swarm._assembly import (
    COORDINATOR_ID,
    MISSION_ID,
    RobotAssembly,
    backhaul_link,
    check_robot_constructors,
    coordinator_config,
    gateway_configs,
    mission_link,
    ring_neighbours,
    run_description,
    same_radio,
    sized_session,
    swarm_ids,
    swarm_sources,
)
from qswarm_net.swarm._channel import (
    DEFAULT_LAG_S,
    LAG_RANGE,
    ChannelConfig,
    LockstepClock,
    run_channel,
    serve_channel,
)
from qswarm_net.swarm._coordinator import (
    CoordinatorRun,
    ResumePoint,
    learn_resume_point,
    run_coordinator,
)
from qswarm_net.swarm._description import RunDescription
from qswarm_net.swarm._errors import (
    JoinError,
    MissionMismatchError,
)
from qswarm_net.swarm._gateway import check_site, run_gateway, wait_for_gateways
from qswarm_net.swarm._histogram import dense, percentiles
from qswarm_net.swarm._host import host_report, host_warning
from qswarm_net.swarm._ids import (
    format_ids,
    parse_ids,
    split_ids,
)
from qswarm_net.swarm._join import check_listen_ports, join_session, joining
from qswarm_net.swarm._launch import (
    LaunchConfig,
    check_processes,
    default_log_dir,
    launch,
)
from qswarm_net.swarm._local import TOPOLOGIES, Swarm, open_swarm, run_swarm
from qswarm_net.swarm._mission import (
    DEFAULT_BACKHAUL,
    MAX_PER_ROBOT_ROBOTS,
    MAX_ROBOTS,
    Mission,
    mission_from,
    read_mission_file,
)
from qswarm_net.swarm._plugins import (
    ENTRY_POINT_GROUPS,
    absolute_robot_entries,
    absolute_spec,
    hosted_robot,
    load_robot,
    load_strategy,
    plugins,
)
from qswarm_net.swarm._result import SwarmResult, complex_rows, rounds_path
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
    "DEFAULT_BACKHAUL",
    "DEFAULT_LAG_S",
    "ENTRY_POINT_GROUPS",
    "LAG_RANGE",
    "MAX_PER_ROBOT_ROBOTS",
    "MAX_ROBOTS",
    "MISSION_ID",
    "ROUTER_SESSIONS",
    "TOPOLOGIES",
    "AgentsConfig",
    "AgentsHost",
    "AgentsReport",
    "Announcement",
    "ChannelConfig",
    "Child",
    "CoordinatorRun",
    "JoinError",
    "LaunchConfig",
    "LockstepClock",
    "Mission",
    "MissionMismatchError",
    "ResumePoint",
    "RobotAssembly",
    "RunDescription",
    "Supervisor",
    "Swarm",
    "SwarmResult",
    "absolute_robot_entries",
    "absolute_spec",
    "backhaul_link",
    "check_listen_ports",
    "check_processes",
    "check_robot_constructors",
    "check_site",
    "complex_rows",
    "coordinator_config",
    "default_log_dir",
    "dense",
    "format_ids",
    "gateway_configs",
    "host_report",
    "host_warning",
    "hosted_robot",
    "join_session",
    "joining",
    "launch",
    "learn_resume_point",
    "load_robot",
    "load_strategy",
    "mission_from",
    "mission_link",
    "open_swarm",
    "parse_ids",
    "percentiles",
    "plugins",
    "qswarm_command",
    "read_mission_file",
    "ring_neighbours",
    "rounds_path",
    "router_config",
    "run_agents",
    "run_channel",
    "run_coordinator",
    "run_description",
    "run_gateway",
    "run_router",
    "run_swarm",
    "same_radio",
    "serve_channel",
    "sized_session",
    "split_ids",
    "swarm_ids",
    "swarm_sources",
    "wait_for_gateways",
]
