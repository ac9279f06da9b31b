"""The public robot API: `Robot`, whose methods are the steps of the paper's loop with the
paper's behaviour by default, and `RobotContext`, what the library gives a robot's code
(docs/robots.md)."""

from qswarm_net.robots._robot import HOOKS, Robot, RobotContext, Timer

__all__ = ["HOOKS", "Robot", "RobotContext", "Timer"]
