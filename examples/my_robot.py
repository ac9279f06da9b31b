"""A robot of your own in the swarm: it trusts its own sensor more than the swarm.

Only the steps it changes are written here; the library keeps the rest (membership, the
round protocol, freshness checks, fragments, the link model, the modelled clock).

    qswarm run --robots 6 --strategy cptp --robot 4-6=examples/my_robot.py:Cautious
"""

from __future__ import annotations

from qswarm_net.robots import Robot

NEAR = 0.8
"""Proximity (0..1, 1 at the target) above which the robot holds its state."""


class Cautious(Robot):
    """Mixes toward the target at half the coordinator's gamma, and not at all once its
    own sensor says it is near the target; says how often it held back."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.reading = 0.0

    def sense(self, proximity, position):
        self.reading = proximity
        return proximity

    def mix(self, psi, gamma, target):
        if self.reading > NEAR:
            self.context.counters["held"] += 1
            return psi
        return super().mix(psi, gamma / 2, target)

    def on_message(self, message, sender):
        if type(message).__name__ == "MissionComplete":
            held = self.context.counters["held"]
            self.context.log.info("robot %d held its state %d times", self.context.robot_id,
                                  held)
