"""One asyncio robot (state, motion, sensors, tasks, message handling), and the robots host
that steps the reference robots of a process together."""

from robot_agent._handlers import REJECTED_INPUT
from robot_agent._host import HostedRobot, RobotsHost, hostable
from robot_agent._io import FLUSH_TIMEOUT_S
from robot_agent._state import RobotState
from robot_agent.agent import RobotAgent
from robot_agent.config import ENCODINGS, STRATEGIES, AgentConfig
from robot_agent.motion import (
    bound_step,
    consensus_delta,
    plan_step,
    separation_delta,
    target_point,
)
from robot_agent.sensors import (
    MAX_TIME_LEFT_S,
    SENSOR_FAULT_CODE,
    Battery,
    BatteryCrossing,
    ProximitySensor,
    SensorFaults,
    proximity,
)
from robot_agent.tasks import TaskBoard

__all__ = [
    "ENCODINGS",
    "FLUSH_TIMEOUT_S",
    "MAX_TIME_LEFT_S",
    "REJECTED_INPUT",
    "SENSOR_FAULT_CODE",
    "STRATEGIES",
    "AgentConfig",
    "Battery",
    "BatteryCrossing",
    "HostedRobot",
    "ProximitySensor",
    "RobotAgent",
    "RobotState",
    "RobotsHost",
    "SensorFaults",
    "TaskBoard",
    "bound_step",
    "consensus_delta",
    "hostable",
    "plan_step",
    "proximity",
    "separation_delta",
    "target_point",
]
