"""The result of a swarm run, as the `--json` schema of `qswarm run` (docs/cli.md)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qswarm_net.files import write_json_atomic
from qswarm_net.launch._description import RunDescription

if TYPE_CHECKING:
    from coordinator import CoordinatorResult

SCHEMA_VERSION = 3
"""3: `messages.stale` (frames overtaken by a newer one of their kind, normal reordering)
counted apart from `messages.rejected` (bad input), and `provenance`; 2: what the processes
wrote (docs/cli.md); 1: `qswarm run` before."""

NOT_REJECTED = ("stale",)
"""Bus causes that are not bad input: a frame overtaken by a newer frame of its kind (link
jitter reorders frames) is dropped as stale, counted in `messages.stale`."""


def _record(obj: Any) -> dict:
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)
    return dict(obj)


def complex_rows(matrix: np.ndarray) -> list[list[list[float]]]:
    """A complex matrix as rows of `[re, im]` pairs (JSON has no complex numbers)."""
    m = np.asarray(matrix, dtype=np.complex128)
    return np.stack([m.real, m.imag], axis=-1).tolist()


@dataclass(slots=True)
class SwarmResult:
    """Everything a run measured; `as_dict()` is the documented JSON schema."""

    config: dict
    rounds: list[dict]
    initial_distance: float | None
    final_distance: float | None
    final_rho: np.ndarray | None
    converged: bool
    messages: dict
    latency_ms: dict
    link: dict
    wall_s: float
    modelled_s: float
    members: list[int] = field(default_factory=list)

    def as_dict(self) -> dict:
        from qswarm_net.provenance import provenance

        return {
            "schema": SCHEMA_VERSION,
            "provenance": provenance(),
            "robots": self.config["robots"],
            "link": self.config["link"],
            "strategy": self.config["strategy"],
            "seed": self.config["seed"],
            "config": self.config,
            "rounds": self.rounds,
            "converged": self.converged,
            "initial": {"trace_distance": self.initial_distance},
            "final": {
                "trace_distance": self.final_distance,
                "rho_swarm": None if self.final_rho is None else complex_rows(self.final_rho),
                "members": self.members,
            },
            "messages": self.messages,
            "latency_ms": self.latency_ms,
            "link_stats": self.link,
            "time": {"wall_s": self.wall_s, "modelled_s": self.modelled_s},
        }

    def write_json(self, path: str | os.PathLike) -> Path:
        """Write `as_dict()` to `path` atomically (temp file + rename: never half-written)."""
        return write_json_atomic(path, self.as_dict(), field="json")


def message_counters(stats: dict) -> dict:
    """The `messages` block of the JSON schema from `Swarm.stats()`."""
    refused = {cause: n for cause, n in stats["rejected"].items() if cause not in NOT_REJECTED}
    return {
        "sent": stats["sent"],
        "delivered": stats["delivered"],
        "stale": int(stats["rejected"].get("stale", 0)),
        "rejected": sum(refused.values()),
        "rejected_by_cause": refused,
        "dropped": stats["dropped"],
        "sent_by_family": stats["sent_by_family"],
        "delivered_by_family": stats["delivered_by_family"],
    }


def build_result(
    description: RunDescription,
    coordinator_result: CoordinatorResult,
    stats: dict,
    *,
    wall_s: float,
) -> SwarmResult:
    """The result of a run from plain data: what it was asked (`description`), what the
    coordinator measured, and the swarm-wide message statistics (`Swarm.stats()`)."""
    rounds = [_record(r) for r in coordinator_result.rounds]
    modelled = sum(float(r.get("modelled_s", 0.0)) for r in rounds)
    return SwarmResult(
        config=description.as_config(),
        rounds=rounds,
        initial_distance=coordinator_result.initial_distance,
        final_distance=coordinator_result.final_distance,
        final_rho=coordinator_result.final_rho,
        converged=bool(coordinator_result.converged),
        messages=message_counters(stats),
        latency_ms=stats["latency_ms"],
        link=stats["link"],
        wall_s=wall_s,
        modelled_s=modelled,
        members=sorted(coordinator_result.members),
    )
