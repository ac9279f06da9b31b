"""The mission's parameters as the coordinator announces them, and the check agents make.

The coordinator process answers queries on `qswarm/<s>/coordinator/mission` with this JSON;
an agents process reads it before its robots announce themselves, adopts what the swarm
shares (size, arena, whether its frames go through a shared radio channel) and refuses a
mission whose link, time scale, strategy or encoding differs from its own flags.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

from qswarm_net.swarm._errors import MissionMismatchError

ANNOUNCEMENT_VERSION = 1
CHECKED = ("link", "time_scale", "strategy", "encoding")


@dataclass(frozen=True, slots=True)
class MissionParams:
    """What every process of one mission must agree on, and what robots adopt."""

    mission_id: int
    robots: int
    link: str
    time_scale: float
    strategy: str
    encoding: str
    seed: int
    arena: tuple[float, float] = (10.0, 10.0)
    target: tuple[float, float] = (8.0, 8.0)
    channel: str = "local"
    """"shared": every process's frames go through the swarm's channel service
    (`qswarm channel`); "local": each process models its own channel."""

    def to_json(self) -> bytes:
        data = asdict(self)
        data["version"] = ANNOUNCEMENT_VERSION
        data["arena"] = list(self.arena)
        data["target"] = list(self.target)
        return json.dumps(data, sort_keys=True).encode()

    @classmethod
    def from_json(cls, payload: bytes) -> MissionParams:
        """Raises ValueError for bytes that are not an announcement of this version."""
        try:
            data = json.loads(payload)
        except ValueError as err:
            raise ValueError(f"not a mission announcement: {err}") from err
        if not isinstance(data, dict) or data.get("version") != ANNOUNCEMENT_VERSION:
            raise ValueError("not a mission announcement of version "
                             f"{ANNOUNCEMENT_VERSION}")
        try:
            mission = cls(
                mission_id=int(data["mission_id"]), robots=int(data["robots"]),
                link=str(data["link"]), time_scale=float(data["time_scale"]),
                strategy=str(data["strategy"]), encoding=str(data["encoding"]),
                seed=int(data["seed"]), arena=tuple(float(v) for v in data["arena"]),
                target=tuple(float(v) for v in data["target"]),
                channel=str(data.get("channel", "local")),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"not a mission announcement: {err!r}") from err
        if mission.channel not in ("local", "shared"):
            raise ValueError(f"not a mission announcement: channel {mission.channel!r}")
        return mission

    def differences(self, **mine: object) -> dict[str, tuple[object, object]]:
        """The checked settings where `mine` differs: {name: (mine, the mission's)}."""
        out = {}
        for name in CHECKED:
            if name not in mine:
                continue
            ours, theirs = mine[name], getattr(self, name)
            if name == "time_scale":
                same = math.isclose(float(ours), float(theirs), rel_tol=1e-9)  # type: ignore[arg-type]
            else:
                same = ours == theirs
            if not same:
                out[name] = (ours, theirs)
        return out

    def check(self, **mine: object) -> None:
        """Raise MissionMismatchError naming every checked setting that differs."""
        diff = self.differences(**mine)
        if diff:
            first = next(iter(diff))
            detail = "; ".join(f"--{name.replace('_', '-')} {ours} here, {theirs} in the "
                               "mission" for name, (ours, theirs) in diff.items())
            raise MissionMismatchError(
                first.replace("_", "-"),
                f"this process's flags differ from the mission the coordinator announced: "
                f"{detail}",
            )
