"""What a swarm run was asked to do, described once and written two ways: the `config` block
of `qswarm run --json` and the MCAP metadata record of a recording."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RunDescription"]


@dataclass(frozen=True, slots=True)
class RunDescription:
    """A run's settings as plain data (the link's name and time scale as resolved)."""

    robots: int
    link: str
    strategy: str
    seed: int
    iterations: int
    tolerance: float
    encoding: str
    target: tuple[float, float]
    arena: tuple[float, float]
    broadcast: bool
    time_scale: float
    topology: str
    swarm: str
    endpoints: tuple[str, ...]
    step_s: float = 1.0
    pace: bool = False

    def as_config(self) -> dict:
        """The `config` block of the `--json` schema (docs/cli.md)."""
        return {
            "robots": self.robots,
            "link": self.link,
            "strategy": self.strategy,
            "seed": self.seed,
            "iterations": self.iterations,
            "tolerance": self.tolerance,
            "encoding": self.encoding,
            "target": list(self.target),
            "arena": list(self.arena),
            "broadcast": self.broadcast,
            "time_scale": self.time_scale,
            "topology": self.topology,
            "swarm": self.swarm,
            "endpoints": list(self.endpoints),
            "step_s": self.step_s,
            "pace": self.pace,
        }

    def as_metadata(self, *, version: str) -> dict[str, str]:
        """The MCAP metadata record of a recording of this run (strings only)."""
        return {
            "profile": self.link,
            "strategy": self.strategy,
            "seed": str(self.seed),
            "robots": str(self.robots),
            "encoding": self.encoding,
            "iterations": str(self.iterations),
            "tolerance": str(self.tolerance),
            "broadcast": str(self.broadcast),
            "time_scale": str(self.time_scale),
            "topology": self.topology,
            "swarm": self.swarm,
            "step_s": str(self.step_s),
            "pace": str(self.pace),
            "version": version,
        }
