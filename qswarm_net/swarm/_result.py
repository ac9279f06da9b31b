"""The result of a swarm run, as the `--json` schema of `qswarm run` (docs/cli.md)."""

from __future__ import annotations

import dataclasses
import os
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qswarm_net.files import write_json_atomic
from qswarm_net.swarm._description import RunDescription

if TYPE_CHECKING:
    from coordinator import CoordinatorResult

SCHEMA_VERSION = 14
"""13: gateway mode (`config.gateways`): each round's `partials`, the PartialDensity frames
summed (0 without gateways), beside `reports`, the robots they cover; `p90_distance_m` is
null in gateway mode (a percentile is not a sum of the sites'); the coordinator's
`partial_*` counters of refused partials in `rejected_input`;
12: in a secure swarm, `membership.equivocations` (identities quarantined because their
key showed up in two hands) and `membership.revoked` (members the deny list sent away),
`rejected_input.coordinator.quarantined` (reports of a quarantined identity), and the bus's
`auth_*` causes (samples whose frame tag was missing, bad or replayed: docs/security.md)
under `rejected_input.bus` and `messages.rejected_by_cause` when there are any;
11: one scoring for every strategy: `score` (the tolerance; `final` position_distance,
mean_distance_m, p90_distance_m and state_distance, the psi-based D or null; `to_tolerance`
rounds, modelled_s, bytes and airtime_s until position_distance first went below the
tolerance, null when never), and per round `position_distance`, `mean_distance_m`,
`p90_distance_m` (null in a round without a report) and the cumulative `bytes_sent` and
`airtime_s` on the air of every node; `config.stop_on`; an agents process's `air_by_round`;
the ideal link counts `link_stats.frames_sent` and `bytes_sent` (it counted none); the
strategies `classical` and `consensus`, whose `trace_distance` is the position-based one;
10: `host`, whether the host kept up with the time scale (`kept_up`; `late_frames`
decided after their modelled time, `behind_s` the model clock trailed the wall clock,
`wait_modelled_s` of host waits in which the swarm's clock ran on: docs/links.md,
"Modelled time and wall time"); `qswarm run` models on the model clock, so its rounds'
`wall_s` and `modelled_s` no longer include the host's own time;
9: `rounds_run`, every round finished, and `rounds` partial beyond 2000 rounds (the first
1000 and the latest 1000; `qswarm run --json FILE` streams every round to
`FILE.rounds.jsonl`, named in `rounds_file`); `latency_ms` read off fixed-size histograms
(buckets 6 % wide) instead of raw samples;
8: `robot_failures` (a robot whose hook raised: its id, the hook, the error);
7: `membership.unadmitted` (members no longer waited for: not bad input) apart from
`rejected_input`, whose `coordinator` block no longer has it; `link_stats.collisions` is the
medium's count of collided transmissions (it was 0 in one process); 6: `config` holds every
`Mission` field under its `--file` name (`step` for `step_s`, `join_timeout`, `neighbours`,
`channel`, the tables), and `topology` says one-session for shared; 5: `channel` in
launch's; 4: `messages.stale` (frames overtaken by a newer one of their kind, normal
reordering) counted apart from `messages.rejected` and `rejected_input` (bad input),
`provenance`, and `config.step_s` and `config.pace`; 3: `rejected_input` (every refused
input by reason, of the buses, the coordinator and the robots) in every writer; 2: what the
processes write (docs/cli.md); 1: `qswarm run` before."""

ROUNDS_SUFFIX = ".rounds.jsonl"


def rounds_path(json_path: str | os.PathLike) -> Path:
    """Where `qswarm run --json FILE` streams every round's record, one JSON object a line:
    FILE with its suffix replaced by `.rounds.jsonl` (`run.json` -> `run.rounds.jsonl`)."""
    path = Path(json_path)
    return path.with_name(path.stem + ROUNDS_SUFFIX)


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
    rejected_input: dict = field(default_factory=dict)
    robot_failures: list[dict] = field(default_factory=list)
    membership: dict = field(default_factory=dict)
    rounds_run: int | None = None
    """Every round finished (`rounds` keeps at most 2 000 of them); None: len(rounds)."""
    score: dict = field(default_factory=dict)
    """The `score` block (`qswarm_net.swarm._score.score_block`)."""
    host: dict = field(default_factory=dict)
    """Whether the host kept up with the time scale (`qswarm_net.swarm._host`)."""

    @property
    def rounds_finished(self) -> int:
        """The number of rounds the run finished, kept in `rounds` or not."""
        return len(self.rounds) if self.rounds_run is None else self.rounds_run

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
            "rounds_run": self.rounds_finished,
            "converged": self.converged,
            "initial": {"trace_distance": self.initial_distance},
            "final": {
                "trace_distance": self.final_distance,
                "rho_swarm": None if self.final_rho is None else complex_rows(self.final_rho),
                "members": self.members,
            },
            "score": self.score,
            "messages": self.messages,
            "rejected_input": self.rejected_input,
            "robot_failures": self.robot_failures,
            "membership": self.membership,
            "latency_ms": self.latency_ms,
            "link_stats": self.link,
            "time": {"wall_s": self.wall_s, "modelled_s": self.modelled_s},
            "host": self.host,
        }

    def write_json(self, path: str | os.PathLike) -> Path:
        """Write `as_dict()` to `path` atomically (temp file + rename: never half-written)."""
        return write_json_atomic(path, self.as_dict(), field="json")


def rejected_input(
    bus: Mapping[str, int], coordinator: Mapping[str, int], robots: Iterable[Mapping[str, int]]
) -> dict:
    """Every input refused, by reason: `bus` (frames the nodes' buses refused), `coordinator`
    (reports it refused) and `robots` (commands and updates they refused, summed), each
    with every known reason (zeros included) but the bus's `stale` (normal reordering, not
    bad input: `messages.stale`); `total` adds them up."""
    from coordinator import REJECTED_INPUT as COORDINATOR_REASONS
    from qswarm_net.transport import REJECTION_CAUSES
    from robot_agent import REJECTED_INPUT as ROBOT_REASONS

    summed: Counter[str] = Counter()
    for counters in robots:
        summed.update({name: counters.get(name, 0) for name in ROBOT_REASONS})
    causes = [name for name in REJECTION_CAUSES if name not in NOT_REJECTED]
    blocks = {  # the bus's stale frames are not bad input: `messages.stale` counts them
        "bus": {name: int(bus.get(name, 0)) for name in causes}
        | {k: int(v) for k, v in bus.items() if k not in REJECTION_CAUSES},
        "coordinator": {name: int(coordinator.get(name, 0)) for name in COORDINATOR_REASONS},
        "robots": {name: int(summed.get(name, 0)) for name in ROBOT_REASONS},
    }
    total = sum(sum(block.values()) for block in blocks.values())
    return {**blocks, "total": total}


def membership(coordinator: Mapping[str, int]) -> dict:
    """The coordinator's membership counters (`coordinator.MEMBERSHIP`, zeros included):
    members it stopped waiting for, counted apart from `rejected_input` (not bad input)."""
    from coordinator import MEMBERSHIP

    return {name: int(coordinator.get(name, 0)) for name in MEMBERSHIP}


def merge_rejected_input(blocks: Iterable[Mapping]) -> dict:
    """The `rejected_input` blocks of several processes added up (reason by reason)."""
    out: dict = {}
    for block in blocks:
        for who, reasons in block.items():
            if who == "total":
                continue
            mine = out.setdefault(who, {})
            for reason, n in reasons.items():
                mine[reason] = mine.get(reason, 0) + int(n)
    out["total"] = sum(sum(reasons.values()) for who, reasons in out.items())
    return out


def robot_failures(robots: Iterable[Any]) -> list[dict]:
    """The robots whose own code failed, by id: {"robot", "hook", "error"} each."""
    found = [dict(r.failure) for r in robots if getattr(r, "failure", None)]
    return sorted(found, key=lambda f: f["robot"])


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
    time_scale: float = 1.0,
    late_frames: int = 0,
    behind_s: float = 0.0,
) -> SwarmResult:
    """The result of a run from plain data: what it was asked (`description`), what the
    coordinator measured, the swarm-wide message statistics (`Swarm.stats()`), and how
    late the host was (`late_frames`, `behind_s`: `_host.loop_lateness`)."""
    from qswarm_net.swarm._host import host_report
    from qswarm_net.swarm._score import score_block

    rounds = [_record(r) for r in coordinator_result.rounds]
    modelled = (coordinator_result.modelled_s if coordinator_result.rounds_run
                else sum(float(r.get("modelled_s", 0.0)) for r in rounds))
    config = description.as_config()
    host = host_report(late_frames=late_frames, behind_s=behind_s, modelled_s=modelled,
                       wait_modelled_s=coordinator_result.host_wait_s * time_scale)
    return SwarmResult(
        config=config,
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
        rejected_input=stats.get("rejected_input", {}),
        robot_failures=stats.get("robot_failures", []),
        membership=stats.get("membership", {}),
        rounds_run=max(coordinator_result.rounds_run, len(rounds)),
        score=score_block(config["tolerance"], rounds,
                          state_distance=coordinator_result.state_distance,
                          reached=coordinator_result.reached),
        host=host,
    )
