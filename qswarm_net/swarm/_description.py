"""What a swarm run was asked to do, written two ways: the `config` block of `--json` and the
MCAP metadata record of a recording. Both are made from the run's `Mission`."""

from __future__ import annotations

import json
from dataclasses import dataclass

from qswarm_net.swarm._mission import Mission

__all__ = ["RunDescription"]


@dataclass(frozen=True, slots=True)
class RunDescription:
    """A run's mission, with the link's name and time scale as resolved, the way its nodes
    were put on sessions (`topology`: one-session, clients or processes) and where the swarm
    listens."""

    mission: Mission
    link: str
    time_scale: float
    topology: str
    endpoints: tuple[str, ...]

    @property
    def robots(self) -> int:
        return self.mission.robots

    @property
    def swarm(self) -> str:
        return self.mission.swarm

    def as_config(self) -> dict:
        """The `config` block of the `--json` schema (docs/cli.md): every mission field,
        the link and time scale as resolved, the topology and the endpoints."""
        config = self.mission.as_dict()
        config.update(link=self.link, time_scale=self.time_scale, target=list(
            self.mission.target_xy), topology=self.topology, endpoints=list(self.endpoints))
        return config

    def as_metadata(self, *, version: str) -> dict[str, str]:
        """The MCAP metadata record of a recording of this run (strings only); `mission` is
        the whole mission as JSON."""
        m = self.mission
        return {
            "profile": self.link,
            "strategy": m.strategy,
            "seed": str(m.seed),
            "robots": str(m.robots),
            "encoding": m.encoding,
            "iterations": str(m.iterations),
            "tolerance": str(m.tolerance),
            "broadcast": str(m.broadcast),
            "time_scale": str(self.time_scale),
            "topology": self.topology,
            "swarm": m.swarm,
            "step_s": str(m.step),
            "pace": str(m.pace),
            "mission": json.dumps(m.as_dict(), sort_keys=True),
            "version": version,
        }
